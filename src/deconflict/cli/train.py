"""``deconflict train``: PPO training of the shared policy, with exact resume."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Annotated, Any

import typer

from deconflict.checks import POSITIVE_INT, SEED, Range
from deconflict.cli import app
from deconflict.cli.command_file import TRAIN_FILE, set_option, write_command_file
from deconflict.cli.common import console, limit_threads, output_dir, ranged
from deconflict.cli.train_parse import (
    check_resume,
    parse_capacities,
    parse_capacity,
    parse_overrides,
    parse_seed_list,
    resumed_config,
)
from deconflict.errors import InputError
from deconflict.sim.config import DECISION_INTERVAL_S, DT_S

THREADS = Range(1, 1024)
"""Allowed ``--threads``."""
DEFAULT_EPISODES = 20000
"""Training episodes of a new run without ``--episodes``."""


@app.command("train")
def train(
    ctx: typer.Context,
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
    selection_capacity: Annotated[
        str | None,
        typer.Option(
            help="DCB capacities of the selection tables that choose best.pt (e.g. 7,none): "
            "--eval-episodes schedules, each planned at every capacity, scored together and "
            "logged per capacity in eval.csv (default: the training capacity)."
        ),
    ] = None,
    selection_count: Annotated[
        str,
        typer.Option(
            help="NMAC count of the selection score: intervals (decision intervals inside "
            "150 m, as the reward counts) or encounters (entries into 150 m, the count "
            "estimated MACs multiply)."
        ),
    ] = "intervals",
    selection_cap: Annotated[
        float | None,
        ranged(
            Range(0, None, unit="NMACs per flight hour"),
            "Keep as best.pt only updates with at most this many NMAC (--selection-count) per "
            "flight hour on the first --selection-capacity's tables, scored on the other "
            "capacities' tables (e.g. 0.025 with 7,none: the lowest no-DCB score among the "
            "updates safe at C = 7); when no update is under it, the pooled score.",
        ),
    ] = None,
    keep_evaluated: Annotated[
        bool,
        typer.Option(
            help="Keep the model of every evaluated update in --out/evaluated/ (to compare "
            "selection rules after the run)."
        ),
    ] = False,
    mixture: Annotated[
        Path | None,
        typer.Option(
            help="Train over a mixture of conditions (TOML: [[condition]] tables of scenario, "
            "capacity or 'none', level, generator and weight > 0; lists expand to every "
            "combination): each episode draws its condition by weight. Replaces --scenario, "
            "--capacity, --level and --heldout-capacity (each condition is held out on its own)."
        ),
    ] = None,
    init_model: Annotated[
        str | None,
        typer.Option(
            help="Warm start: begin from this policy's weights (a shipped name such as "
            "marl-c7, or a model file) instead of random ones. The run keeps its feature "
            "scales; its detection, range, timing and width must match the run's."
        ),
    ] = None,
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
            "ent_coef_final in [0, 10] or none, value_warmup (updates) >= 0, ema_decay in "
            "[0, 1) (selection flies a moving average of the weights), kl_adapt and kl_adapt_final "
            "in (0, 10] or none (an adaptive step size aiming at that approximate KL per "
            "update, falling log-linearly to kl_adapt_final); norm_adv, "
            "norm_reward, clip_vloss, separate_critic, anneal_lr and anneal_clip (the clip range "
            "falls linearly to 0 over the run) are true or false."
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
    seed_values = None if seeds is None else parse_seed_list(seeds, seed)
    if seed_values is not None and (resume is not None or heldout_episodes == 0):
        raise InputError(
            "--seeds trains new runs into --out and compares their held-out numbers: give "
            "--out (not --resume) and --heldout-episodes >= 1"
        )
    if resume is not None and init_model is not None:
        raise InputError("--init-model sets up a new run; a resumed run keeps its own start")
    if resume is not None and out is not None:
        raise InputError("give --out DIR for a new run or --resume DIR to continue one, not both")
    if resume is not None:
        check_resume(resume, reward, ppo)
        if overwrite:
            raise InputError("--overwrite replaces the run of --out; --resume continues one")
    elif out is None:
        raise InputError("give --out DIR for a new run, or --resume DIR to continue one")
    conditions = None
    if mixture is not None:
        conditions = _read_mixture(mixture, resume, scenario, capacity, level, heldout_capacity)
    if out is not None:
        output_dir(out, "the training run")
    import torch

    from deconflict.rl.ppo import PPOConfig
    from deconflict.rl.rewards import RewardWeights
    from deconflict.rl.train import TrainConfig
    from deconflict.rl.train_folder import TrainFolder, config_text

    torch.set_num_threads(max(1, threads))
    if resume is not None:
        cfg = resumed_config(resume, TrainConfig)
        written = (resume / "config.json").read_text(encoding="utf-8")
        folder = TrainFolder(resume, written)
        if episodes is not None:  # an explicit --episodes sets a new total for the run
            cfg = dataclasses.replace(cfg, episodes=episodes)
            set_option(resume / TRAIN_FILE, "episodes", episodes)
        text = config_text(cfg.to_json(), cfg.table_sets())
        if text != written:  # a new total, or fields added since
            folder.write_text("config.json", text)
    else:
        assert out is not None  # checked above
        cfg = TrainConfig(
            scenario=scenario,
            capacity=parse_capacity(capacity),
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
            heldout_capacity=parse_capacities(heldout_capacity, "--heldout-capacity"),
            selection_capacity=None
            if selection_capacity is None
            else parse_capacities(selection_capacity, "--selection-capacity"),
            selection_count=selection_count,
            selection_cap=selection_cap,
            keep_evaluated=keep_evaluated,
            pipeline=pipeline,
            retire_overtime=retire_overtime,
            dt_s=dt_s,
            decision_interval_s=decision_interval_s,
            mixture=conditions,
            init_model=init_model,
            ppo=PPOConfig(
                **{"anneal_lr": anneal_lr, **parse_overrides(PPOConfig, ppo or [], "--ppo")}
            ),
            reward=RewardWeights(**parse_overrides(RewardWeights, reward or [], "--reward")),
        )
        if cfg.init_model is not None:  # refuse a mismatched start before any folder is made
            from deconflict.rl.rollout_worker import RolloutRunner

            RolloutRunner(cfg)
        if seed_values is not None:
            out.mkdir(parents=True, exist_ok=True)
            write_command_file(out, ctx, TRAIN_FILE)
            _train_seeds(cfg, out, seed_values, overwrite)
            return
        folder = TrainFolder(out, config_text(cfg.to_json(), cfg.table_sets()), overwrite)
        write_command_file(out, ctx, TRAIN_FILE)
    _open_and_run(cfg, folder)


def _read_mixture(
    path: Path, resume: Path | None, scenario: str, capacity: str, level: str, heldout: str
) -> Any:
    """The conditions of ``--mixture``; the options it replaces must be left at their
    defaults (a resumed run keeps its own mixture)."""
    if resume is not None:
        raise InputError("--mixture sets up a new run; a resumed run keeps its own mixture")
    given = [
        name
        for name, value, default in (
            ("--scenario", scenario, "icm-paper-v1"),
            ("--capacity", capacity, "10"),
            ("--level", level, "high"),
            ("--heldout-capacity", heldout, "7,none"),
        )
        if value != default
    ]
    if given:
        raise InputError(
            f"--mixture names the network, capacity and level of every condition, and holds "
            f"out each condition: leave out {', '.join(given)}"
        )
    from deconflict.airspace import load_scenario
    from deconflict.rl.mixture import load_mixture

    return load_mixture(path, load_scenario)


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
