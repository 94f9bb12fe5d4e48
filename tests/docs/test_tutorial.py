"""The tutorial notebook runs from top to bottom in a fresh kernel of this interpreter."""

from __future__ import annotations

import sys
from pathlib import Path

import nbformat
from jupyter_client.kernelspec import KernelSpecManager, NoSuchKernel
from nbclient import NotebookClient

NOTEBOOK = Path(__file__).resolve().parents[2] / "docs" / "tutorial.ipynb"
TIMEOUT_S = 300


def test_tutorial_executes(tmp_path: Path) -> None:
    try:
        spec = KernelSpecManager().get_kernel_spec("python3")
    except NoSuchKernel as exc:  # ipykernel (the docs extra) ships the python3 kernel spec
        raise AssertionError("no python3 kernel: pip install -e '.[docs]'") from exc
    assert spec.argv[0] in {"python", "python3", sys.executable}, spec.argv
    nb = nbformat.read(NOTEBOOK, as_version=4)
    client = NotebookClient(
        nb, timeout=TIMEOUT_S, kernel_name="python3", resources={"metadata": {"path": tmp_path}}
    )
    client.execute()
    errors = [o for c in nb.cells for o in c.get("outputs", []) if o.output_type == "error"]
    assert not errors
    verdicts = "".join(str(o.get("data", {})) for c in nb.cells for o in c.get("outputs", []))
    assert "tls_verdict" in verdicts
