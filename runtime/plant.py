"""A scene with one parameter set resolved once: what every simulator takes.

``simulate`` resolves the settings at its entrance (``Model.parameters``) and passes a ``Plant`` down; nothing below
it goes back to ``Model`` with a dict. The contacts, their nominal restitutions and the rigid model are built once
per plant (lazily: a compliant run never builds the rigid model).
"""

from __future__ import annotations

from functools import cached_property

import numpy as np

from .contact import Contact
from .errors import SettingError
from .mechanics import Mechanics


class Plant:
    """``model`` (a loaded ``Model``) at ``params`` (its ``Parameters``) with joint torques ``u`` [N m] held
    constant (default zero; one per ``model.inputs``)."""

    def __init__(self, model, params, u=None):
        self.model, self.params = model, params
        self.u = np.zeros(len(model.inputs)) if u is None else np.asarray(u, dtype=float)
        if self.u.shape != (len(model.inputs),):
            raise SettingError(f"inputs u = {self.u!r}: allowed {len(model.inputs)} values "
                               f"({', '.join(model.inputs) or 'the scene has no inputs'}) [N m]")

    @cached_property
    def contacts(self) -> list[Contact]:
        """The scene's contacts at these parameters (``Model.contacts``)."""
        return self.model.contacts(self.params)

    @cached_property
    def mechanics(self) -> Mechanics:
        """The rigid model (``runtime.mechanics``) at these parameters and inputs."""
        return Mechanics(self.model, self.params, self.contacts, self.u)

    def restitutions(self, chi=None) -> np.ndarray:
        """Each contact's restitution chi (m,): ``chi`` (a number for all, or a sequence) or each stopper's
        nominal one (eq 17; a chain stopper with a constant c: at the scene's start). Refuses a chi outside [0, 1]."""
        x0 = self.model.initial_state
        if chi is None:
            values = [c.restitution(x0) for c in self.contacts]
        else:
            given = np.atleast_1d(np.asarray(chi, dtype=float))
            if given.shape not in ((1,), (len(self.contacts),)):
                raise SettingError(f"chi = {chi!r}: allowed one number, or one per stopper "
                                   f"({', '.join(c.name for c in self.contacts)})")
            values = list(np.broadcast_to(given, (len(self.contacts),)))
        for c, value in zip(self.contacts, values):
            if not (0 <= float(value) <= 1):
                raise SettingError(f"{c.name}.chi = {value!r}: allowed 0 <= chi <= 1")
        return np.array(values, dtype=float)
