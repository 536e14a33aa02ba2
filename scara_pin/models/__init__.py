"""Robot models the library ships: :mod:`scara_pin.models.scara`, the paper's SCARA."""

__all__: list[str] = []
