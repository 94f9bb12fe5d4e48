"""How far the kept weights move between consecutive evaluations (``../../PREREGISTERED-step.md``).

    python params.py OUT.csv MODEL [MODEL ...]

MODELs are a run's kept ``evaluated/update-*.pt``, in order. One row per consecutive pair: the
later model's row of ``log.csv``, the relative move ||b - a|| / ||a|| over the weights that the
greedy policy uses (all but the value's), and the largest such move of one parameter tensor
(its name beside).
"""

from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd
import torch

from deconflict.rl.model import load_model


def main() -> None:
    out, paths = Path(sys.argv[1]), [Path(p) for p in sys.argv[2:]]
    rows, before, label = [], None, None
    for path in paths:
        net, _, extra = load_model(path)
        value_only = net.value_parameter_prefixes()
        now = {
            k: v.detach().double()
            for k, v in net.state_dict().items()
            if not k.startswith(value_only)
        }
        if before is not None:
            diff = sum(float(((now[k] - before[k]) ** 2).sum()) for k in now)
            size = sum(float((before[k] ** 2).sum()) for k in now)
            per = {
                k: float((now[k] - before[k]).norm() / before[k].norm().clamp_min(1e-12))
                for k in now
            }
            top = max(per, key=per.__getitem__)
            rows.append(
                {
                    "from": label,
                    "update": extra["update"] - 1,
                    "relative_move": (diff / size) ** 0.5,
                    "largest_tensor_move": per[top],
                    "largest_tensor": top,
                }
            )
        before, label = now, extra["update"] - 1
    pd.DataFrame(rows).to_csv(out, index=False, float_format="%.6g")


if __name__ == "__main__":
    torch.set_num_threads(1)
    main()
