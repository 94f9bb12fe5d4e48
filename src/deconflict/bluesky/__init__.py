"""Interoperability with the BlueSky simulator (TU Delft; ``bluesky-simulator`` 1.1.x).

* :mod:`~deconflict.bluesky.scn`: ``.scn`` commands of an episode, written and read back;
* :mod:`~deconflict.bluesky.export`: one episode of an experiment as a ``.scn`` file, with
  the advisories of a recorded tactical run;
* :mod:`~deconflict.bluesky.session`: the process's BlueSky simulation, started once, every
  command checked;
* :mod:`~deconflict.bluesky.driver` and :mod:`~deconflict.bluesky.runner`: our episodes and
  policies flown inside BlueSky, measured with our separation monitor and metric tables;
* :mod:`~deconflict.bluesky.compare`: the cross-validation tables of both engines;
* :mod:`~deconflict.bluesky.geo`: local metres <-> lat/lon, true -> calibrated airspeed.

BlueSky is an optional extra (``pip install 'deconflict[bluesky]'``); only the session,
driver and runner need it, and they import it when a session starts.
"""
