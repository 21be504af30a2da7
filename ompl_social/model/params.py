"""Model parameters: the paper's Table I plus the constants the paper leaves open.

References
----------
Mu et al., "Online Robot Motion Planning Methodology Guided by Group Social Proxemics
Feature", Table I; docs/design.md for the constants the paper leaves open.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

__all__ = ["SocialParams"]


@dataclass(frozen=True, kw_only=True)
class SocialParams:
    """Every constant of the social model, one field per symbol.

    Make variants with :func:`dataclasses.replace` or :meth:`with_overrides`.
    """

    # --- group clustering, eqs 1-6 -----------------------------------------------------
    a: float = 5.102  #: a, eq 5 (= I^2 / lambda), dimensionless (|Delta| in metres)
    b: float = 0.748  #: b, Weibull shape of eq 4-5, dimensionless
    c: float = 0.087  #: c, heading offset of eq 3, dimensionless
    #: a_thres, cut threshold on eta_ij (Section II.A.3); the paper gives no value.
    #: 0.7 is the middle of the plateau of F1 >= 0.78 (0.6-0.8) on Cocktail Party
    #: (README, "Choosing the clustering threshold").
    a_thres: float = 0.7
    #: speed (m/s) below which a person counts as static (the four cluster kinds)
    static_speed: float = 0.2
    # --- motion-aware clustering (not in the paper; docs/grouping.md) --------------------
    #: sigma_d, distance scale (m) of the coherent-motion score of two walking people,
    #: exp(-|Delta|^2 / 2 sigma_d^2 - |v_i - v_j|^2 / 2 sigma_v^2) (grouping.motion_coherence)
    motion_distance: float = 1.5
    #: sigma_v, relative-velocity scale (m/s) of the coherent-motion score
    motion_speed: float = 0.5
    #: w_h in [0, 1], weight of the paper's eta for a pair that both walk (a walker's heading
    #: is its walking direction, weak evidence of attention); static pairs always use 1
    motion_heading_weight: float = 0.5

    # --- proxemics field, eqs 7-12 ------------------------------------------------------
    alpha: float = -615.0  #: alpha, dipole coefficient of eqs 7-8 (Table I)
    #: L, metres per model length unit: eqs 7-8 are evaluated at offset / L. The paper's
    #: literal values (L = 1) put a lone person's OOP 4.7 m ahead; 0.25 puts it 1.18 m
    #: ahead, a social interaction distance (docs/design.md, "Length scale").
    length_scale: float = 0.25
    #: radius (m) inside which the field is clipped to its value on this circle
    personal_radius: float = 0.45

    # --- observation positions and gaze spaces, eqs 13-19 -------------------------------
    beta: float = -32.0  #: beta, social damping coefficient of eq 14 (Table I)
    gaze_r: float = 0.05  #: r, gaze point distance of eqs 17-18 in metres (Table I "gamma")
    arrive_threshold: float = 0.9  #: A_r above which the robot has arrived (eq 25)
    #: farthest an OOP may be from the group's nearest member (m): Hall's public distance,
    #: close phase (3.6-7.6 m), beyond which one no longer takes part. A root of eq 13
    #: farther out is not an OOP: it comes from degenerate geometry (members at one point
    #: or all facing one way, whose dipoles add up while eq 14's damping shrinks as
    #: e^-n / n). The farthest root seen on data/ (every 10th frame) was 5.5 m.
    oop_reach: float = 7.6

    # --- VMD-RRT* cost, eqs 20-24 --------------------------------------------------------
    delta_dis: float = 1.0  #: delta_dis, weight of the length term (Table I)
    delta_dir: float = 5.0  #: delta_dir, weight of the field-direction term (Table I)
    delta_mag: float = 7.0  #: delta_mag, weight of the field-magnitude term (Table I)
    w: float = 1.25  #: w of eq 23; Table I gives only w/l = 5/4, we normalise l = 1
    l: float = 1.0  #: l of eq 23
    #: V0, reference magnitude of the F_mag integrand ln(1 + |V_gC| / V0) (docs/design.md)
    field_ref: float = 1.0

    # --- cruise, Section II.C.3 / III ---------------------------------------------------
    r_rob: float = 1.9  #: r_rob, radius of the robot motion space in metres (Table I)
    d_thres: float = 0.4  #: D_thres, minimum distance to any person in metres (Table I)

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise ValueError(f"SocialParams.{f.name} must be a number, got {v!r}")
            if not math.isfinite(v):
                raise ValueError(f"SocialParams.{f.name} must be finite, got {v!r}")
            object.__setattr__(self, f.name, float(v))
        positive = ("a", "b", "length_scale", "personal_radius", "field_ref", "r_rob",
                    "motion_distance", "motion_speed")
        for name in positive:
            if getattr(self, name) <= 0:
                raise ValueError(f"SocialParams.{name} must be > 0, got {getattr(self, name)}")
        nonneg = ("c", "gaze_r", "static_speed", "delta_dis", "delta_dir", "delta_mag", "l",
                  "d_thres")
        for name in nonneg:
            if getattr(self, name) < 0:
                raise ValueError(f"SocialParams.{name} must be >= 0, got {getattr(self, name)}")
        if not self.oop_reach > self.personal_radius:
            raise ValueError(f"SocialParams.oop_reach must exceed personal_radius "
                             f"({self.personal_radius}), got {self.oop_reach}")
        if not 0.0 < self.a_thres < 1.0:
            raise ValueError(f"SocialParams.a_thres must be in (0, 1), got {self.a_thres}")
        if not 0.0 <= self.motion_heading_weight <= 1.0:
            raise ValueError("SocialParams.motion_heading_weight must be in [0, 1], got "
                             f"{self.motion_heading_weight}")
        if not 0.0 < self.arrive_threshold <= 1.0:
            raise ValueError(
                f"SocialParams.arrive_threshold must be in (0, 1], got {self.arrive_threshold}"
            )
        if self.w <= self.l:
            raise ValueError(
                f"SocialParams.w must exceed l so the direction cost stays positive "
                f"(got w={self.w}, l={self.l})"
            )
        if self.alpha == 0 or self.beta == 0:
            raise ValueError("SocialParams.alpha and beta must be non-zero")

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        """Names of all fields, in declaration order."""
        return tuple(f.name for f in dataclasses.fields(cls))

    def with_overrides(self, overrides: dict[str, Any]) -> SocialParams:
        """Return a copy with ``overrides`` applied; unknown names raise ``ValueError``."""
        unknown = sorted(set(overrides) - set(self.field_names()))
        if unknown:
            raise ValueError(
                f"unknown SocialParams field(s) {', '.join(unknown)}; "
                f"accepted: {', '.join(self.field_names())}"
            )
        return dataclasses.replace(self, **overrides)

    def to_dict(self) -> dict[str, float]:
        """Plain dict of every field (for JSON / YAML output)."""
        return dataclasses.asdict(self)

    @classmethod
    def paper_literal(cls, **overrides: Any) -> SocialParams:
        """Table I taken literally in metres (length scale 1).

        Examples
        --------
        >>> SocialParams.paper_literal().length_scale, SocialParams().length_scale
        (1.0, 0.25)
        """
        return cls(length_scale=1.0, **overrides)
