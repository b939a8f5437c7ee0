"""`ConfigInContext`: a LeafSystem's settings as one abstract parameter of its Context."""

from __future__ import annotations

import dataclasses

from pydrake.common.value import AbstractValue


class ConfigInContext:
    """Mixin for a LeafSystem whose settings are one dataclass with a `seed` field, held as an
    abstract parameter: each Context has its own (`SetConfig`, `SetSeed`), and a cache entry or
    output port that depends on `all_parameters_ticket()` is recomputed when it changes."""

    def _DeclareConfig(self, config) -> None:
        self._config_parameter = self.DeclareAbstractParameter(AbstractValue.Make(config))

    def GetConfig(self, context):
        """The settings in `context` (this system's own Context)."""
        return context.get_abstract_parameter(self._config_parameter).get_value()

    def SetConfig(self, context, config) -> None:
        """Sets the settings in `context` (this system's own Context)."""
        context.get_mutable_abstract_parameter(self._config_parameter).set_value(config)

    def SetSeed(self, context, seed: int) -> None:
        """Sets the settings' seed in `context` (this system's own Context)."""
        self.SetConfig(context, dataclasses.replace(self.GetConfig(context), seed=int(seed)))
