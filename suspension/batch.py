"""Many cars at once: ``simulate_batch`` runs variants (and roads) of one scenario as one fleet in
lockstep (``sim.simulate_fleet``): one MuJoCo model, one compiled call per simulated second.

Each car's metrics equal those of ``sim.simulate`` for it alone (the fleet model has no end
stops, so no car's arithmetic depends on its neighbours; tested to the bit).
"""

from __future__ import annotations

from dataclasses import replace

from .road import RoadProfile
from .sim import SimConfig, Variant, simulate_fleet


def simulate_batch(cfg: SimConfig, variants: list[Variant], roads: list[RoadProfile] | None = None, *,
                   engine: str = "auto") -> list[dict[str, float]]:
    """Metrics of each variant on the car of ``cfg``, car k on ``roads[k]`` (default ``cfg.road``)."""
    if not variants:
        raise ValueError("a batch needs one or more variants")
    roads = roads or [cfg.road] * len(variants)
    if len(roads) != len(variants):
        raise ValueError(f"{len(variants)} variants need {len(variants)} roads, got {len(roads)}")
    cfgs = [replace(cfg, road=r, progress=False) for r in roads]
    return [r.metrics for r in simulate_fleet(cfgs, variants, engine=engine)]


__all__ = ["simulate_batch"]
