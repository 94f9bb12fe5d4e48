"""The policy at the one input that most of the cliff's flips share, over the whole run (not
registered: written after ``explain.py`` found that input).

    python margin.py FLIPS.csv.gz OUT.csv MODEL [MODEL ...]

The input is the most frequent flipped own-feature row of FLIPS (``explain.py``'s output) with
no intruder: a lone departure's first decision. One row per MODEL (a ``.pt`` file or
``A.pt@ALPHA@B.pt``): its row of ``log.csv``, the three advisories' probabilities there, the
logit of speed-up minus that of hold, and the greedy advisory.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pandas as pd
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from probe import weights  # noqa: E402

from deconflict.rl.observations import INTRUDER_FEATURES, OWN_FEATURES  # noqa: E402


def main() -> None:
    flips, out = pd.read_csv(sys.argv[1]), Path(sys.argv[2])
    own_cols = [f"own_{n}" for n in OWN_FEATURES]
    flips = flips[(flips["kind"] == "flip") & (flips["intruders"] == 0)]
    top = flips.groupby(own_cols).size().idxmax()
    own = torch.tensor(np.asarray(top, dtype=np.float32)[None, :])
    intruders = torch.zeros((1, 1, len(INTRUDER_FEATURES)))
    mask = torch.zeros((1, 1), dtype=torch.bool)
    rows = []
    for spec in sys.argv[3:]:
        net, label = weights(spec)
        net.eval()
        with torch.no_grad():
            logits = net.logits(own, intruders, mask)[0]
        p = torch.softmax(logits, -1).numpy()
        rows.append({
            "update": label, "p_slow": p[0], "p_hold": p[1], "p_up": p[2],
            "up_minus_hold": float(logits[2] - logits[1]), "greedy": int(logits.argmax()),
            **dict(zip(own_cols, top, strict=True)),
        })
    pd.DataFrame(rows).to_csv(out, index=False, float_format="%.6g")


if __name__ == "__main__":
    torch.set_num_threads(1)
    main()
