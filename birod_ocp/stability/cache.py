"""The energy formulation of each transcription, built the first time an index is asked for.

    form = FORMULATIONS.get(tr)      # built on the first call for tr, the same object after

A `Problem` with `solve.stability: on` builds none at construction: its first successful solve
asks for the index (Problem._finish -> assess), which builds it; later solves (sweep steps,
descents, the eigenmode figure) reuse it. The cache holds the transcriptions weakly, so the
formulation lives as long as its transcription (a refinement's discarded meshes free theirs); the
formulation keeps no reference to the transcription (stability/formulation.py).
"""
from __future__ import annotations

import threading
import weakref

from .formulation import EnergyFormulation

__all__ = ["FormulationCache", "FORMULATIONS"]


class FormulationCache:
    """Transcription -> EnergyFormulation, built on first request. `built` counts the formulations
    this cache has built (a test of laziness reads it: zero after a Problem's construction)."""

    def __init__(self):
        self._forms: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
        self._lock = threading.Lock()  # threaded atlas workers: one build per transcription
        self.built = 0

    def get(self, tr) -> EnergyFormulation:
        with self._lock:
            form = self._forms.get(tr)
            if form is None:
                form = self._forms[tr] = EnergyFormulation(tr)
                self.built += 1
            return form

    def __contains__(self, tr) -> bool:
        return tr in self._forms

    def __len__(self) -> int:
        return len(self._forms)


FORMULATIONS = FormulationCache()  # the process's cache (stability.formulation)
