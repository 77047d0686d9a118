"""The engine's error for input it cannot take (its own module: every engine module may raise it)."""


class SettingError(ValueError):
    """A setting, option or input the scene cannot take.

    Raised before anything runs (nothing is written). The message names the setting, its value and what
    is allowed, e.g. ``setting 'chi' = 2: allowed 0 < chi <= 1 ...``. A ``ValueError``.
    """
