"""The paper study on top of the engine: the run plan of ``selfimpact reproduce`` (``reproduce``), the
paper's printed values (``values``), the claims table and Tables 1-2 (``claims``), Figs 2-14
(``figures``) and what both share (``study``, ``energy_levels``)."""
