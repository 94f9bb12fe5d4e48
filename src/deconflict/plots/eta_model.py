"""An ETA-uncertainty model (:mod:`deconflict.strategic.eta_model`): passage-time error bands
against planned time since release, and the pair buffer a robust plan takes from them."""

from __future__ import annotations

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from deconflict.strategic.eta_model import LEVELS, EtaModel


def plot_eta_model(model: EtaModel, ax: Axes, quantile: float = 0.95) -> Axes:
    """Error quantiles (1–99 % and 5–95 % bands, median) per τ bin, and the buffer at
    ``quantile`` for two flights at the same τ."""
    table = np.asarray(model.quantiles_s)
    tau = (np.arange(len(table)) + 0.5) * model.bin_s

    def level(q: float) -> np.ndarray:
        return np.array([np.interp(q, LEVELS, row) for row in table])

    ax.fill_between(tau, level(0.01), level(0.99), alpha=0.15, color="C0", label="1–99 %")
    ax.fill_between(tau, level(0.05), level(0.95), alpha=0.3, color="C0", label="5–95 %")
    ax.plot(tau, level(0.5), color="C0", label="median error")
    buffers = np.diag(model.pair_buffer_table(quantile))
    ax.plot(tau, buffers, color="C3", ls="--", label=f"pair buffer (q = {quantile:g})")
    ax.axhline(0.0, color="0.5", lw=0.8)
    p = model.provenance
    ax.set_title(
        f"{p['network']}, tactical {p['tactical']}, {p.get('uncertainty_label', '')}",
        fontsize=9,
    )
    ax.set_xlabel("planned time since release τ (s)")
    ax.set_ylabel("actual − planned passage time (s)")
    ax.legend(fontsize=8)
    return ax


def eta_model_figure(model: EtaModel, quantile: float = 0.95) -> Figure:
    """One-panel figure of :func:`plot_eta_model`."""
    fig = Figure(figsize=(6.4, 4.0), layout="constrained")
    FigureCanvasAgg(fig)
    plot_eta_model(model, fig.add_subplot(), quantile)
    return fig
