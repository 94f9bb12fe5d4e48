"""MkDocs hook: the tables of the site are generated at build time, never typed by hand.

A page asks for a table with an HTML comment on a line of its own:

* ``<!-- cli: simulate -->`` (or ``experiment pmac``): the usage line, the command's help and
  one row per option, read from the typer app (:data:`deconflict.cli.app`) through the
  same ``get_help_record`` that ``--help`` prints.
* ``<!-- table: both-bases -->``: a results table computed from the saved reproduction in
  ``docs/data/reproduce/`` (the output of ``deconflict reproduce``); see :data:`TABLES`.
* ``<!-- csv: benchmarks/dcb_scaling.csv -->``: a saved CSV under ``docs/data/`` as it is.

An unknown directive, command, table or file raises, so ``mkdocs build --strict`` fails.
``tests/docs/test_docs.py`` imports this file to check that every option of every command is
on some page and that no page names an option that does not exist.
"""

from __future__ import annotations

import csv
import json
import math
import re
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

DOCS = Path(__file__).resolve().parent
DATA = DOCS / "data"
REPRODUCE = DATA / "reproduce"
DIRECTIVE = re.compile(r"^<!--\s*(cli|table|csv)\s*:\s*(.+?)\s*-->\s*$", re.MULTILINE)
LEVELS = ("high", "medium", "low")
BASES = {"default": REPRODUCE, "paper": REPRODUCE / "paper_basis"}
VERDICT_LETTER = {"meets": "m", "fails": "f", "undecided": "u"}
COMPARISON_METHODS = {
    "no intervention": "no intervention",
    "rule": "rule-based",
    "MARL": "MARL (`{default}`)",
    "DCB C=1": "DCB C=1",
    "rule+DCB C=4": "rule + DCB C=4",
    "MARL+DCB C=7": "MARL + DCB C=7",
}
"""Method name in the saved tables -> its label on the page (``{default}``: the saved
reproduction's default policy, :func:`default_policy`), in the paper's order."""


def default_policy() -> str:
    """The policy a saved row without a model name flew: the default of the saved reproduction
    (the first of ``reproduce.json``'s shipped policies), whatever the code's default is now."""
    saved = json.loads((REPRODUCE / "reproduce.json").read_text(encoding="utf-8"))
    return str(saved["shipped_policies"][0]["name"])


# -- MkDocs entry point --------------------------------------------------------------------


def on_page_markdown(markdown: str, page: Any, config: Any, files: Any) -> str:
    """Replace every directive of a page by its generated table."""
    return expand(markdown)


def expand(markdown: str) -> str:
    """The page with every ``<!-- kind: argument -->`` directive replaced by its table."""

    def render(match: re.Match[str]) -> str:
        kind, argument = match.group(1), match.group(2)
        if kind == "cli":
            return render_command(argument)
        if kind == "table":
            if argument not in TABLES:
                raise KeyError(f"unknown table {argument!r}; known: {', '.join(TABLES)}")
            return TABLES[argument]()
        return render_csv(DATA / argument)

    return DIRECTIVE.sub(render, markdown)


# -- the CLI -----------------------------------------------------------------------------


def _root() -> Any:
    import typer

    from deconflict import cli

    cli.register_all()
    group = typer.main.get_group(cli.app)
    return group, group.make_context("deconflict", [], resilient_parsing=True)


def commands() -> dict[str, tuple[Any, Any]]:
    """Every leaf command by its path (``"experiment pmac"``) -> (command, click context)."""
    found: dict[str, tuple[Any, Any]] = {}

    def walk(command: Any, path: list[str], ctx: Any) -> None:
        if hasattr(command, "list_commands"):
            for name in command.list_commands(ctx):
                sub = command.get_command(ctx, name)
                walk(sub, [*path, name], type(ctx)(sub, info_name=name, parent=ctx))
        else:
            found[" ".join(path)] = (command, ctx)

    group, ctx = _root()
    walk(group, [], ctx)
    return found


def option_names(path: str) -> list[str]:
    """Every option spelling of one command (``--labels``, ``--no-labels``, ``-s``)."""
    command, _ = commands()[path]
    return [
        name
        for param in command.params
        if param.param_type_name == "option" and not param.hidden
        for name in (*param.opts, *param.secondary_opts)
    ]


def render_command(path: str) -> str:
    """Usage, help and the option table of one command, as ``--help`` shows them."""
    known = commands()
    if path not in known:
        raise KeyError(f"unknown command {path!r}; known: {', '.join(known)}")
    command, ctx = known[path]
    usage = " ".join(command.collect_usage_pieces(ctx))
    lines = [
        f"`deconflict {path} {usage}`",
        "",
        _cell(command.help or "").replace("\\|", "|"),
        "",
        "| option or argument | meaning |",
        "|---|---|",
    ]
    for param in command.params:
        record = None if getattr(param, "hidden", False) else param.get_help_record(ctx)
        if record is not None:
            lines.append(f"| `{_cell(record[0])}` | {_text(record[1])} |")
    return "\n".join(lines) + "\n"


# -- saved tables ----------------------------------------------------------------------------


def read_csv(path: Path) -> list[dict[str, str]]:
    """Rows of a saved CSV file as dicts (a missing file raises, naming it)."""
    with path.open(newline="", encoding="utf-8") as handle:
        return list(csv.DictReader(handle))


def render_csv(path: Path) -> str:
    """A saved CSV under ``docs/data/`` as a markdown table, cells as written."""
    with path.open(newline="", encoding="utf-8") as handle:
        rows = list(csv.reader(handle))
    return markdown_table(rows[0], rows[1:])


def markdown_table(header: list[str], rows: list[list[str]]) -> str:
    """A markdown table; ``|`` inside a cell is escaped."""
    out = ["| " + " | ".join(_cell(h) for h in header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(_cell(c) for c in row) + " |" for row in rows]
    return "\n".join(out) + "\n"


def _cell(text: str) -> str:
    return " ".join(str(text).split()).replace("|", "\\|")


def _text(text: str) -> str:
    """Help text as a table cell: no markdown emphasis or HTML is read into it."""
    return _cell(text).replace("*", "\\*").replace("<", "&lt;")


def fmt(value: str | float | None) -> str:
    """A number to about three significant figures without exponents; empty -> ``–``."""
    if value is None or value == "":
        return "–"
    x = float(value)
    if math.isnan(x):
        return "–"
    if x == 0:
        return "0"
    if abs(x) >= 100:
        return f"{x:.0f}"
    return f"{x:.3g}"


def _summary(basis: str, name: str = "comparison_summary.csv") -> dict[tuple[str, str], dict]:
    return {(r["method"], r["level"]): r for r in read_csv(BASES[basis] / name)}


def _paper(metric: str) -> dict[tuple[str, str], str]:
    rows = read_csv(REPRODUCE / "comparison.csv")
    return {
        (r["method"], r["level"]): r["paper"]
        for r in rows
        if r["basis"] == "default" and r["metric"] == metric
    }


def _levels(rows: dict, method: str, column: str, verdict: bool = True) -> str:
    values = " / ".join(fmt(rows[(method, level)][column]) for level in LEVELS)
    if not verdict:
        return values
    letters = " ".join(VERDICT_LETTER[rows[(method, lv)]["tls_verdict"]] for lv in LEVELS)
    return f"{values} ({letters})"


def table_both_bases() -> str:
    """Estimated MACs / 1e5 fh at high / medium / low demand on both bases, with verdicts."""
    default, paper_basis = _summary("default"), _summary("paper")
    paper = _paper("mac_est_per_100k_fh")
    rows = [
        [
            label.format(default=default_policy()),
            _levels(default, method, "mac_est_per_100k_fh"),
            _levels(paper_basis, method, "mac_est_per_100k_fh"),
            " / ".join(fmt(paper[(method, level)]) for level in LEVELS),
        ]
        for method, label in COMPARISON_METHODS.items()
    ]
    return markdown_table(["method", "default basis", "paper basis", "paper"], rows)


def table_comparison(basis: str = "default") -> str:
    """Every headline metric of the comparison, ours ± CI beside the paper (high demand)."""
    summary = _summary(basis)
    metrics = {
        "lowc_per_fh": "LoWC/fh",
        "mac_est_per_100k_fh": "est. MAC / 1e5 fh",
        "alerts_per_flight": "alerts/flight",
        "airborne_delay_s": "airborne delay s",
        "ground_delay_s": "ground delay s",
    }
    papers = {metric: _paper(metric) for metric in metrics}
    rows = []
    for method, label in COMPARISON_METHODS.items():
        for level in LEVELS:
            row = summary[(method, level)]
            cells = [label.format(default=default_policy()), level]
            for metric in metrics:
                ours = f"{fmt(row[metric])} ± {fmt(row[metric + '_ci95'])}"
                cells.append(f"{ours} ({fmt(papers[metric].get((method, level)))})")
            rows.append(cells)
    return markdown_table(["method", "demand", *metrics.values()], rows)


def table_comparison_paper_basis() -> str:
    """:func:`table_comparison` on the paper basis."""
    return table_comparison("paper")


def table_tls() -> str:
    """Largest capacity whose verdict is *meets*, per tactical method, on both bases."""
    rows = []
    for basis in BASES:
        for r in read_csv(BASES[basis] / "tls.csv"):
            rows.append(
                [
                    basis,
                    r["tactical"],
                    r["largest_capacity_meeting_tls"] or "none",
                    fmt(r["ground_delay_s_at_that_capacity"]),
                    r["undecided_capacities"] or "–",
                    r["paper_largest_capacity"],
                ]
            )
    header = ["basis", "tactical", "largest C meeting the TLS", "ground delay s at it"]
    return markdown_table([*header, "undecided C", "paper"], rows)


def table_capacity_sweep() -> str:
    """Capacity sweep at high demand: est. MACs / 1e5 fh per C, both bases, and the paper's."""
    rows = []
    for basis in BASES:
        by_tactical: dict[str, list[dict[str, str]]] = {}
        for r in read_csv(BASES[basis] / "capacity_sweep.csv"):
            by_tactical.setdefault(r["tactical"], []).append(r)
        for tactical, sweep in by_tactical.items():
            sweep.sort(key=lambda r: float(r["capacity"]))
            cells = [
                f"{fmt(r['mac_est_per_100k_fh'])} {VERDICT_LETTER[r['tls_verdict']]}" for r in sweep
            ]
            rows.append([basis, tactical, ", ".join(cells)])
    for tactical, sweep in by_tactical.items():
        rows.append(
            ["the paper", tactical, ", ".join(fmt(r["paper_mac_est_per_100k_fh"]) for r in sweep)]
        )
    return markdown_table(["basis", "tactical", "C = 1 … 11 (verdict)"], rows)


def table_marl_policies() -> str:
    """Every shipped policy at high demand, with and without DCB C=7, on both bases."""
    columns = [(m, b) for m in ("MARL", "MARL+DCB C=7") for b in BASES]
    cells: dict[str, dict[tuple[str, str], str]] = {}
    for method, basis in columns:
        for r in read_csv(BASES[basis] / "marl_policies.csv"):
            if r["method"] == method and r["level"] == "high":
                model = r["model"] or default_policy()
                verdict = VERDICT_LETTER[r["tls_verdict"]]
                cells.setdefault(model, {})[(method, basis)] = (
                    f"{fmt(r['mac_est_per_100k_fh'])} {verdict}"
                )
    paper = _paper("mac_est_per_100k_fh")
    rows = [[f"`{model}`", *(c.get(col, "–") for col in columns)] for model, c in cells.items()]
    rows.append(
        ["paper", fmt(paper[("MARL", "high")]), "", fmt(paper[("MARL+DCB C=7", "high")]), ""]
    )
    header = ["policy", "MARL, default", "MARL, paper basis"]
    return markdown_table([*header, "MARL + DCB C=7, default", "MARL + DCB C=7, paper basis"], rows)


def table_marl_spread() -> str:
    """Spread of the MARL rows over the shipped policies: min, median, max of est. MACs."""
    rows = []
    for basis in BASES:
        for r in read_csv(BASES[basis] / "marl_spread.csv"):
            stat = "mac_est_per_100k_fh"
            rows.append(
                [
                    basis,
                    r["level"],
                    r["method"],
                    r["policies"],
                    " / ".join(fmt(r[f"{stat}_{q}"]) for q in ("min", "median", "max")),
                    f"{r['tls_meets']} / {r['tls_fails']} / {r['tls_undecided']}",
                ]
            )
    header = ["basis", "demand", "method", "policies", "est. MAC min / median / max"]
    return markdown_table([*header, "meets / fails / undecided"], rows)


def table_pmac() -> str:
    """P(MAC|NMAC) on every count of both bases, with bootstrap 95 % CIs."""
    rows = []
    for name, label in (("pmac.json", "default (remove both)"), ("pmac_paper.json", "paper")):
        saved = json.loads((REPRODUCE / name).read_text(encoding="utf-8"))
        for count, b in saved["bases"].items():
            interval = f"{fmt(b['ci95_low'])}–{fmt(b['ci95_high'])}"
            rows.append(
                [label, count, fmt(b["p_mac_given_nmac"]), interval, fmt(b["mac"]), fmt(b["nmac"])]
            )
    return markdown_table(
        ["basis (at a MAC)", "count", "P(MAC|NMAC)", "95 % CI", "MACs", "NMACs"], rows
    )


def table_dcb_paper_eta() -> str:
    """Ground delay of DCB with the authors' fixed ETAs (``dcb_paper_eta.csv``)."""
    rows = [
        [r["capacity"], r["level"], f"{fmt(r['ground_delay_s'])} ± {fmt(r['ground_delay_s_ci95'])}"]
        for r in read_csv(REPRODUCE / "dcb_paper_eta.csv")
    ]
    return markdown_table(["C", "demand", "ground delay s (paper ETA preset)"], rows)


def table_setup() -> str:
    """Where the saved reproduction comes from (``manifest.json``, ``reproduce.json``)."""
    manifest = json.loads((REPRODUCE / "manifest.json").read_text(encoding="utf-8"))
    spec = json.loads((REPRODUCE / "reproduce.json").read_text(encoding="utf-8"))
    rows = [
        ["command", "`" + " ".join(["deconflict", *manifest["command"][1:]]) + "`"],
        ["git SHA", manifest["git_sha"][:12]],
        ["runs per configuration", str(spec["spec"]["runs"])],
        ["root seed", str(spec["seed"])],
        ["workers", str(spec["workers"])],
        ["policy", str(spec["model"])],
    ]
    return markdown_table(["", "value"], rows)


TABLES: dict[str, Callable[[], str]] = {
    "setup": table_setup,
    "both-bases": table_both_bases,
    "comparison": table_comparison,
    "comparison-paper-basis": table_comparison_paper_basis,
    "tls": table_tls,
    "capacity-sweep": table_capacity_sweep,
    "marl-policies": table_marl_policies,
    "marl-spread": table_marl_spread,
    "pmac": table_pmac,
    "dcb-paper-eta": table_dcb_paper_eta,
}
"""Table name (as in ``<!-- table: NAME -->``) -> function rendering it from ``docs/data``."""


def pages() -> Iterator[tuple[Path, str]]:
    """Every markdown page of the site, expanded (for the tests)."""
    for path in sorted(DOCS.rglob("*.md")):
        if DATA not in path.parents:
            yield path, expand(path.read_text(encoding="utf-8"))
