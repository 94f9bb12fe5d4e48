"""Start-up: ``--help`` and argument errors load no heavy library, the static command table
matches the commands, and a plain ``simulate`` never imports torch (issue 14).

No timing here (that is ``benchmarks/startup.py``): what is checked is ``sys.modules`` of a
fresh interpreter after the command.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest
import typer

import deconflict.cli
from deconflict.cli import COMMANDS, app

HEAVY = ("torch", "scipy", "matplotlib", "numba", "pandas", "numpy", "highspy", "ray")

PROBE = """
import json, sys
from deconflict.cli import main
code = 0
try:
    main(sys.argv[1:])
except SystemExit as exc:
    code = exc.code
heavy = sorted({m.split('.')[0] for m in sys.modules} & set(HEAVY))
print("\\nPROBE" + json.dumps({"code": code, "heavy": heavy}))
""".replace("HEAVY", repr(HEAVY))


def probe(*args: str, cwd=None) -> dict:
    """Run ``deconflict ARGS`` in a fresh interpreter; its exit code and the heavy modules it
    imported."""
    out = subprocess.run(
        [sys.executable, "-c", PROBE, *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=300,
    )
    line = [x for x in out.stdout.splitlines() if x.startswith("PROBE")]
    assert line, (out.stdout, out.stderr)
    return json.loads(line[-1][len("PROBE") :])


@pytest.mark.parametrize(
    "args",
    [
        ["--help"],
        [],
        ["simulate", "--help"],
        ["train", "--help"],
        ["experiment", "--help"],
        ["experiment", "capacity-sweep", "--help"],
        ["experiment", "strategic-frontier", "--help"],
        ["experiment", "strategic-frontier", "--spacings", "0"],  # ours, before numpy
        ["reproduce", "--help"],
        ["simulate", "--batch-size", "many"],  # typer's own argument error
        ["simulate", "--runs", "0"],  # ours, before the heavy imports
        ["simulate", "--runs", "auto"],  # no cap
        ["simulat"],  # unknown command (with a suggestion)
    ],
)
def test_help_and_argument_errors_import_no_heavy_library(args):
    res = probe(*args)
    assert res["code"] in (0, 2), res
    assert res["heavy"] == [], f"deconflict {' '.join(args)} imported {res['heavy']}"


def test_plain_simulate_does_not_import_torch(tmp_path):
    res = probe("simulate", "--runs", "1", "--json", "--out", str(tmp_path / "run"))
    assert res["code"] == 0
    assert "torch" not in res["heavy"] and "matplotlib" not in res["heavy"]
    assert "numba" in res["heavy"]  # it did simulate


def test_static_command_table_matches_the_commands():
    deconflict.cli.register_all()
    group = typer.main.get_group(app)
    registered = set(group.commands)
    assert registered == set(COMMANDS)
    for name, (_, short) in COMMANDS.items():
        command = group.commands[name]
        first = " ".join((command.help or "").split("\n\n")[0].split())
        assert " ".join(short.split()) == first, name


def test_numba_kernels_load_from_the_disk_cache_in_a_fresh_process(tmp_path):
    env = {**os.environ, "NUMBA_DEBUG_CACHE": "1"}
    cmd = [
        sys.executable,
        "-m",
        "deconflict.cli",
        "simulate",
        "--runs",
        "1",
        "--tactical",
        "rule",
        "--out",
    ]
    for k in range(2):  # the first call may compile (and save); the second must only load
        out = subprocess.run(
            [*cmd, str(tmp_path / f"r{k}")], capture_output=True, text=True, env=env, timeout=300
        )
        assert out.returncode == 0, out.stderr[-2000:]
    log = out.stdout + out.stderr
    assert "data loaded" in log
    assert "data saved" not in log, "a kernel was compiled again in a fresh process"
