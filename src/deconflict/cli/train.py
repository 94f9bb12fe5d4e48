"""``deconflict train``: PPO training of the shared policy, with exact resume."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Annotated, Any

import typer

from deconflict.checks import POSITIVE_INT, SEED, Range
from deconflict.cli import app
from deconflict.cli.common import console, limit_threads, output_dir, ranged
from deconflict.errors import InputError
from deconflict.sim.config import DECISION_INTERVAL_S, DT_S

THREADS = Range(1, 1024)
"""Allowed ``--threads``."""
DEFAULT_EPISODES = 20000
"""Training episodes of a new run without ``--episodes``."""


def _one_capacity(text: str, option: str = "--capacity") -> int | None:
    if text.lower() == "none":
        return None
    try:
        value = int(text)
    except ValueError:
        raise InputError(f"{option} must be an integer or 'none' (got '{text}')") from None
    if value < 1:
        raise InputError(f"{option} must be >= 1 (got {value})")
    return value


def _capacity(text: str) -> int | None | tuple[int | None, ...]:
    """``10``, ``none``, or a mix like ``5,7,9,none`` (the pool is split evenly among them)."""
    parts = [p.strip() for p in text.split(",") if p.strip()]
    if not parts:
        raise InputError("--capacity is empty: give an integer, 'none', or a list like 5,7,none")
    values = tuple(_one_capacity(p) for p in parts)
    return values[0] if len(values) == 1 else values


def _capacities(text: str, option: str) -> tuple[int | None, ...]:
    """A list of capacities like ``7,none`` (at least one, no duplicates)."""
    parts = [p.strip() for p in text.split(",") if p.strip()]
    if not parts:
        raise InputError(f"{option} is empty: give capacities like 7,none")
    values = tuple(_one_capacity(p, option) for p in parts)
    if len(set(values)) != len(values):
        raise InputError(f"{option} names a capacity twice (got '{text}')")
    return values


SEED_COUNT = Range(1, 1000)
"""Allowed ``--seeds N``."""


def _seed_list(text: str, first: int) -> list[int]:
    """``--seeds``: ``N`` (N seeds from ``first`` on) or a list like ``0,3,7``.

    Raises:
        InputError: not a count or a list of seeds, or a seed given twice.
    """
    parts = [p.strip() for p in text.split(",") if p.strip()]
    try:
        values = [int(p) for p in parts]
    except ValueError:
        raise InputError(
            f"--seeds takes a count N or a list of seeds like 0,1,2 (got '{text}')"
        ) from None
    if not values:
        raise InputError("--seeds is empty: give a count N or a list of seeds like 0,1,2")
    if len(values) == 1 and "," not in text:
        SEED_COUNT.check("--seeds N", values[0])
        return list(range(first, first + values[0]))
    twice = sorted({v for v in values if values.count(v) > 1})
    if twice:
        raise InputError(f"--seeds lists seed {twice[0]} twice: give each seed once")
    for v in values:
        SEED.check("--seeds", v)
    return values


def _overrides(cls: type, items: list[str], option: str) -> dict[str, Any]:
    """``NAME=VALUE`` pairs for fields of the dataclass ``cls``, converted to each field's type."""
    fields = {f.name: f for f in dataclasses.fields(cls)}
    defaults = cls()
    out: dict[str, Any] = {}
    for item in items:
        name, sep, text = item.partition("=")
        name = name.strip().replace("-", "_")
        if not sep or name not in fields:
            raise InputError(
                f"{option} takes NAME=VALUE with NAME one of {', '.join(fields)} (got '{item}')"
            )
        default = getattr(defaults, name)
        text = text.strip()
        try:
            if isinstance(default, bool):
                if text.lower() not in ("true", "false", "1", "0"):
                    raise ValueError
                value: Any = text.lower() in ("true", "1")
            elif default is None or text.lower() == "none":
                value = None if text.lower() == "none" else float(text)
            else:
                value = type(default)(text)
        except ValueError:
            kind = {bool: "true or false", int: "an integer", float: "a number"}.get(
                type(default), "a number or none"
            )
            raise InputError(f"{option} {name} must be {kind} (got '{text}')") from None
        out[name] = value
    return out


def _check_resume(resume: Path, reward: list[str] | None, ppo: list[str] | None) -> None:
    """``--resume DIR`` names a training run folder and sets up nothing new."""
    if reward or ppo:
        raise InputError("--reward and --ppo set up a new run; a resumed run keeps its own")
    if not (resume / "config.json").is_file():
        raise InputError("not a training run directory (no config.json)", source=str(resume))


def _resumed_config(resume: Path, config_cls: Any) -> Any:
    """The :class:`~deconflict.rl.train.TrainConfig` saved in ``resume/config.json``."""
    path = resume / "config.json"
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(
            f"cannot read the run's configuration ({exc}): the folder is damaged; start a new "
            "run with --out",
            source=str(path),
        ) from None
    if not isinstance(data, dict) or not isinstance(data.get("train"), dict):
        raise InputError("not a training run configuration (no 'train' table)", source=str(path))
    try:
        return config_cls.from_json(data["train"])
    except InputError as exc:
        raise InputError(
            f"{exc}; the folder is damaged or from another version", source=str(path)
        ) from None


@app.command("train")
def train(
    scenario: Annotated[str, typer.Option(help="Scenario name or network file.")] = "icm-paper-v1",
    capacity: Annotated[
        str,
        typer.Option(
            help="DCB capacity of the training tables, 'none' for Δ only, or a mix "
            "(e.g. 5,7,9,none: the pool and the evaluation set split evenly among them)."
        ),
    ] = "10",
    dcb_method: Annotated[
        str, typer.Option(help="Planner for the training tables: heuristic or milp.")
    ] = "heuristic",
    level: Annotated[str, typer.Option(help="Demand level of the training tables.")] = "high",
    detection: Annotated[
        str, typer.Option(help="Intruder detection: forward (Stackelberg) or all.")
    ] = "forward",
    episodes: Annotated[
        int | None,
        ranged(
            Range(1, 1_000_000_000),
            "Training episodes in total (default 20000; with --resume, a new total).",
        ),
    ] = None,
    episodes_per_update: Annotated[int, ranged(Range(1, 100_000), "Episodes per PPO update.")] = 32,
    pool_size: Annotated[
        int, ranged(Range(1, 1_000_000), "Schedule tables in the training pool.")
    ] = 100,
    eval_every: Annotated[
        int, ranged(POSITIVE_INT, "Updates between greedy evaluations (best model).")
    ] = 10,
    eval_episodes: Annotated[
        int, ranged(Range(1, 100_000), "Tables in the fixed evaluation set.")
    ] = 32,
    heldout_episodes: Annotated[
        int,
        ranged(
            Range(0, 100_000),
            "Held-out tables per held-out condition, flown by best.pt and by no intervention "
            "at the end for heldout.json; disjoint from the training pool and the selection "
            "tables (0: no held-out report).",
        ),
    ] = 30,
    heldout_capacity: Annotated[
        str,
        typer.Option(
            help="DCB capacities of the held-out conditions, each reported on its own "
            "(e.g. 7,none: C = 7 and no DCB), planned by --dcb-method at --level."
        ),
    ] = "7,none",
    seed: Annotated[int, ranged(SEED, "Root seed.")] = 0,
    seeds: Annotated[
        str | None,
        typer.Option(
            help="Train this run once per seed, one after the other, into --out/seed-<k>/, "
            "then write the spread of the held-out numbers (min/median/max over seeds) to "
            "--out/spread.csv: a count N (seeds --seed .. --seed + N - 1, N in [1, 1000]) or "
            "a list like 0,3,7 (each seed once; '5,' is the one seed 5)."
        ),
    ] = None,
    threads: Annotated[int, ranged(THREADS, "torch threads for the PPO update.")] = 1,
    anneal_lr: Annotated[
        bool, typer.Option(help="Decay the learning rate linearly to 0 over the run.")
    ] = False,
    retire_overtime: Annotated[
        bool,
        typer.Option(
            help="A flight past its maximum flying time pays -1 and leaves the learning "
            "(paper); --no-retire-overtime: it pays -1 once and stays controlled, as in "
            "evaluation."
        ),
    ] = True,
    reward: Annotated[
        list[str] | None,
        typer.Option(
            help="Reward weight override NAME=VALUE, repeatable, for any field of "
            "deconflict.rl.rewards.RewardWeights (e.g. --reward delay_penalty=0 for the "
            "paper's reward; an unknown NAME lists them all). Range: penalties in [0, 1000], "
            "max_time_factor in (0, 100], 0 < nmac_m < lowc_m <= 100000 m."
        ),
    ] = None,
    ppo: Annotated[
        list[str] | None,
        typer.Option(
            help="PPO hyper-parameter override NAME=VALUE, repeatable, for any field of "
            "deconflict.rl.ppo.PPOConfig (e.g. --ppo learning_rate=5e-5; an unknown NAME "
            "lists them all). Range: learning_rate in (0, 1], gamma and gae_lambda in [0, 1], "
            "clip_coef in (0, 10], ent_coef in [0, 10], vf_coef in [0, 100], update_epochs in "
            "[1, 1000], minibatch_size >= 1, max_grad_norm > 0, target_kl in (0, 10] or none, "
            "ent_coef_final in [0, 10] or none; norm_adv, norm_reward, clip_vloss and "
            "anneal_lr are true or false."
        ),
    ] = None,
    pipeline: Annotated[
        bool,
        typer.Option(
            help="Fly the next update's episodes in a second process while this one learns "
            "(one update of policy lag; uses two cores)."
        ),
    ] = True,
    dt_s: Annotated[
        float, ranged(DT_S, "Integration step of the training simulator (s).", "--dt")
    ] = 1.0,
    decision_interval_s: Annotated[
        float,
        ranged(
            DECISION_INTERVAL_S,
            "Decision interval of training (s), a whole multiple of --dt; recorded in the "
            "model, which must be evaluated at the same interval.",
            "--decision-interval",
        ),
    ] = 5.0,
    out: Annotated[
        Path | None,
        typer.Option(
            help="Run directory (config, log.csv, checkpoints, best.pt). An existing run with "
            "the same options resumes; other options are refused (see --overwrite, --resume)."
        ),
    ] = None,
    resume: Annotated[
        Path | None,
        typer.Option(help="Continue the run in this directory exactly where it stopped."),
    ] = None,
    overwrite: Annotated[
        bool,
        typer.Option(
            help="Replace the training run in --out (only a training run folder is replaced)."
        ),
    ] = False,
) -> None:
    """Train the attention policy with PPO on DCB-conditioned schedule tables."""
    limit_threads()
    seed_values = None if seeds is None else _seed_list(seeds, seed)
    if seed_values is not None and (resume is not None or heldout_episodes == 0):
        raise InputError(
            "--seeds trains new runs into --out and compares their held-out numbers: give "
            "--out (not --resume) and --heldout-episodes >= 1"
        )
    if resume is not None and out is not None:
        raise InputError("give --out DIR for a new run or --resume DIR to continue one, not both")
    if resume is not None:
        _check_resume(resume, reward, ppo)
        if overwrite:
            raise InputError("--overwrite replaces the run of --out; --resume continues one")
    elif out is None:
        raise InputError("give --out DIR for a new run, or --resume DIR to continue one")
    else:
        output_dir(out, "the training run")
    import torch

    from deconflict.rl.ppo import PPOConfig
    from deconflict.rl.rewards import RewardWeights
    from deconflict.rl.train import TrainConfig
    from deconflict.rl.train_folder import TrainFolder, config_text

    torch.set_num_threads(max(1, threads))
    if resume is not None:
        cfg = _resumed_config(resume, TrainConfig)
        written = (resume / "config.json").read_text(encoding="utf-8")
        folder = TrainFolder(resume, written)
        if episodes is not None:  # an explicit --episodes sets a new total for the run
            cfg = dataclasses.replace(cfg, episodes=episodes)
        text = config_text(cfg.to_json(), cfg.table_sets())
        if text != written:  # a new total, or fields added since
            folder.write_text("config.json", text)
    else:
        assert out is not None  # checked above
        cfg = TrainConfig(
            scenario=scenario,
            capacity=_capacity(capacity),
            dcb_method=dcb_method,
            level=level,
            detection=detection,
            episodes=DEFAULT_EPISODES if episodes is None else episodes,
            episodes_per_update=episodes_per_update,
            seed=seed,
            pool_size=pool_size,
            eval_every=eval_every,
            eval_episodes=eval_episodes,
            heldout_episodes=heldout_episodes,
            heldout_capacity=_capacities(heldout_capacity, "--heldout-capacity"),
            pipeline=pipeline,
            retire_overtime=retire_overtime,
            dt_s=dt_s,
            decision_interval_s=decision_interval_s,
            ppo=PPOConfig(**{"anneal_lr": anneal_lr, **_overrides(PPOConfig, ppo or [], "--ppo")}),
            reward=RewardWeights(**_overrides(RewardWeights, reward or [], "--reward")),
        )
        if seed_values is not None:
            _train_seeds(cfg, out, seed_values, overwrite)
            return
        folder = TrainFolder(out, config_text(cfg.to_json(), cfg.table_sets()), overwrite)
    _open_and_run(cfg, folder)


def _open_and_run(cfg: Any, folder: Any) -> None:
    """Start the run of ``folder`` (or resume it) and train it to its end."""
    from deconflict.experiments.rundir import manifest, write_json
    from deconflict.rl.train import Trainer

    trainer = Trainer(cfg, folder.path)
    if folder.state == "new":
        write_json(folder.path / "manifest.json", manifest(cfg.seed))
    else:
        trainer.restore()
        console.print(f"resuming {folder.path} at update {trainer.update} of {cfg.updates}")
    _run(trainer, folder)


def _train_seeds(cfg: Any, out: Path, seeds: list[int], overwrite: bool) -> None:
    """``--seeds``: the run once per seed into ``out/seed-<k>/``, then ``out/spread.csv``."""
    from deconflict.folders import atomic_write_text
    from deconflict.rl.seeds import spread_table
    from deconflict.rl.train_folder import TrainFolder, config_text

    reports = {}
    for k in seeds:
        one = dataclasses.replace(cfg, seed=k)
        path = out / f"seed-{k}"
        console.print(f"seed {k} ({seeds.index(k) + 1} of {len(seeds)}): {path}")
        _open_and_run(
            one, TrainFolder(path, config_text(one.to_json(), one.table_sets()), overwrite)
        )
        reports[k] = json.loads((path / "heldout.json").read_text(encoding="utf-8"))
    table = spread_table(reports)
    atomic_write_text(out / "spread.csv", table.to_csv(index=False))
    from rich.table import Table

    shown = Table(title=f"held-out spread over {len(seeds)} seeds ({out / 'spread.csv'})")
    for name in ("condition", "metric", "min", "median", "max"):
        shown.add_column(name, justify="left" if name in ("condition", "metric") else "right")
    for row in table.itertuples(index=False):
        shown.add_row(
            row.condition, row.metric, *(f"{v:.4g}" for v in (row.min, row.median, row.max))
        )
    console.print(shown)


def _run(trainer: Any, folder: Any) -> None:
    """Train with a progress bar; Ctrl-C or a dead worker say what is kept and how to go on."""
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeRemainingColumn,
    )

    from deconflict.rl.train import RolloutWorkerDied

    cfg, run_dir = trainer.cfg, folder.path
    command = f"deconflict train --resume {run_dir}"
    with Progress(
        TextColumn("training"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeRemainingColumn(),
        TextColumn("{task.fields[info]}"),
        console=console,
    ) as progress:
        task = progress.add_task("updates", total=cfg.updates, completed=trainer.update, info="")

        def on_update(row: dict[str, float]) -> None:
            info = (
                f"reward/agent {row['reward_per_agent']:.3f}  NMAC/ep {row['nmac_per_episode']:.1f}"
                f"  {row['episodes_per_s']:.1f} ep/s"
            )
            progress.update(task, completed=trainer.update, info=info)

        try:
            trainer.train(on_update)
        except KeyboardInterrupt:
            progress.stop()
            kept = f"{trainer.saved_update} of {cfg.updates} updates (the last checkpoint)"
            console.print(folder.interrupted(kept, command))
            raise typer.Exit(130) from None
        except RolloutWorkerDied as exc:
            console.print(
                f"[bold red]error:[/] {exc}. The run is saved up to update "
                f"{trainer.saved_update}; continue it exactly with `{command}`"
            )
            raise typer.Exit(1) from exc
    console.print(
        f"done: {trainer.update} updates; models in {run_dir} (best.pt, last.pt), "
        f"log in {run_dir / 'log.csv'}"
    )
