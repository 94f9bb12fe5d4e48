"""deconflict: integrated conflict management for Urban Air Mobility.

Layers, lowest first; a module imports only from its own package or from the layers before
it, never from a later one nor from a sibling in braces:

    airspace → demand → sim → {strategic, tactical, metrics} → rl → {methods, plots}
    → experiments → bluesky → cli

Beneath them all are the top-level modules the chain does not name (``units``, ``errors``,
``checks``, ``folders`` (the owner of every run folder),
``threads``, ``_lazy``) and this file. :mod:`deconflict.methods` (the tactical methods by
name) sits above ``rl`` because it names the learned policy next to the rule-based one.
:mod:`deconflict.bluesky` (export to, and flights inside, the BlueSky simulator) sits above
``experiments`` because it flies the episodes an experiment configuration builds.
Imports inside functions and under ``TYPE_CHECKING`` count too, and no imports go round in
a cycle: ``tests/test_layers.py`` checks both, reading the chain from this docstring.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("deconflict")
except PackageNotFoundError:  # running from a source tree without installation
    __version__ = "0.0.0+unknown"

__all__ = ["__version__"]
