"""Bridge parameters: geometry, sections, materials, supports and traffic mass in one place.

:class:`BridgeParameters` is a frozen dataclass. ``BridgeParameters.paper()`` loads the
calibrated curved five-span bridge from ``bridge_fmu/data/paper_bridge.toml``;
``BridgeParameters.simply_supported`` and ``BridgeParameters.continuous_beam`` build straight
test beams that use the same element code.

Support restraints are named in the deck frame at the support: ``longitudinal`` (along the
tangent), ``lateral`` (horizontal, normal to the tangent), ``vertical``, ``torsion``
(rotation about the tangent), ``rotation_lateral`` (about the lateral axis: vertical bending)
and ``rotation_vertical`` (about the vertical axis: lateral bending).
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path
from typing import Any

__all__ = [
    "RESTRAINTS",
    "BridgeParameters",
    "Material",
    "Pier",
    "Section",
    "Support",
]

RESTRAINTS = (
    "longitudinal",
    "lateral",
    "vertical",
    "torsion",
    "rotation_lateral",
    "rotation_vertical",
)


@dataclass(frozen=True)
class Material:
    """Linear elastic isotropic material.

    Parameters
    ----------
    youngs_modulus
        E [Pa].
    poisson_ratio
        ν [-]; the shear modulus is G = E / (2(1 + ν)).
    density
        ρ [kg/m³].
    """

    youngs_modulus: float
    poisson_ratio: float
    density: float

    @property
    def shear_modulus(self) -> float:
        """G [Pa]."""
        return self.youngs_modulus / (2.0 * (1.0 + self.poisson_ratio))


@dataclass(frozen=True)
class Section:
    """Cross-section of a frame element, axes in the element frame.

    Parameters
    ----------
    area
        A [m²].
    i_y
        Second moment of area about the local y axis [m⁴] (bending in the local x–z plane;
        for the deck, whose local z is up, this is vertical bending).
    i_z
        Second moment of area about the local z axis [m⁴] (for the deck: lateral bending).
    torsion_constant
        Saint-Venant torsion constant J [m⁴].
    """

    area: float
    i_y: float
    i_z: float
    torsion_constant: float

    @property
    def polar_moment(self) -> float:
        """I_y + I_z [m⁴], for the torsional mass moment of inertia ρ·(I_y + I_z)."""
        return self.i_y + self.i_z


@dataclass(frozen=True)
class Support:
    """A support of the deck at a span boundary.

    Parameters
    ----------
    boundary
        Index of the span boundary, 0 (start of the deck) .. number of spans (end).
    restraints
        Names from :data:`RESTRAINTS` of the restrained displacements, in the deck frame.
    """

    boundary: int
    restraints: tuple[str, ...]


@dataclass(frozen=True)
class Pier:
    """A reinforced-concrete pier monolithic with the deck and fixed at its base.

    Parameters
    ----------
    boundary
        Index of the span boundary it carries (1 .. number of spans − 1).
    height
        Height from the fixed base to the pier top [m].
    section
        Uncracked section; local y along the deck tangent, local z horizontal across it
        (``i_y`` governs transverse sway, ``i_z`` longitudinal sway).
    """

    boundary: int
    height: float
    section: Section


@dataclass(frozen=True)
class BridgeParameters:
    """Every number that defines the bridge model.

    Attributes
    ----------
    radius
        Plan radius of the deck axis [m], positive turning left; ``inf`` for a straight deck.
    spans
        Span lengths along the deck axis [m].
    azimuth0
        Heading of the deck axis at its start, clockwise from North [rad].
    cant
        Cant angle of both tracks on the bridge [rad], positive raising the right rail.
    deck_material, deck_section
        Deck girder material and uncracked section (local z up).
    superimposed_mass
        Superimposed dead mass carried by the deck (ballast, sleepers, rails, parapets,
        cables) [kg/m], lumped on the deck axis.
    superimposed_gyration_radius
        Radius of gyration of the superimposed mass about the deck axis [m].
    track_offsets
        Lateral offset e_j of track j = 1, 2, ... from the deck axis [m], + left.
    rail_height
        Height of the rail-head plane (at the track centre line) above the deck centroid [m].
    piers, pier_material
        Piers and their material.
    pier_top_offset
        Rigid vertical offset from a pier top up to the deck centroid [m].
    supports
        Deck supports (abutments and bearings), in the deck frame.
    pier_flexure_factor, deck_torsion_factor
        Effective (cracked) stiffness factors (EC8): pier flexural stiffness and deck
        torsional stiffness are multiplied by these.
    max_element_length
        Largest deck element length [m]; each span is divided into equal elements.
    pier_element_length
        Largest pier element length [m].
    traffic_load
        Characteristic traffic line load Q_k per loaded track [N/m] (LM71: 80 kN/m).
    traffic_mass_factor
        ψ_2 in the quasi-permanent traffic mass ψ_2·Q_k/g (EC8 for railway bridges: 0.3).
    traffic_tracks
        Tracks (1-based) that carry the traffic mass.
    gravity
        g [m/s²], converts Q_k to a mass.
    name
        Label of the parameter set.
    """

    radius: float
    spans: tuple[float, ...]
    azimuth0: float
    cant: float
    deck_material: Material
    deck_section: Section
    superimposed_mass: float
    superimposed_gyration_radius: float
    track_offsets: tuple[float, ...]
    rail_height: float
    piers: tuple[Pier, ...] = ()
    pier_material: Material | None = None
    pier_top_offset: float = 0.0
    supports: tuple[Support, ...] = ()
    pier_flexure_factor: float = 0.5
    deck_torsion_factor: float = 0.5
    max_element_length: float = 2.0
    pier_element_length: float = 2.0
    traffic_load: float = 80.0e3
    traffic_mass_factor: float = 0.3
    traffic_tracks: tuple[int, ...] = (1, 2)
    gravity: float = 9.81
    name: str = field(default="bridge", compare=False)

    def __post_init__(self) -> None:
        problems = self._problems()
        if problems:
            lines = "\n".join(f"  - {p}" for p in problems)
            raise ValueError(f"invalid bridge parameters:\n{lines}")

    # -- derived quantities --------------------------------------------------------------
    @property
    def length(self) -> float:
        """Deck length along its axis [m]."""
        return float(sum(self.spans))

    @property
    def boundaries(self) -> tuple[float, ...]:
        """Arc length σ of each span boundary [m], 0 .. length."""
        out = [0.0]
        for span in self.spans:
            out.append(out[-1] + span)
        return tuple(out)

    @property
    def deck_mass_per_length(self) -> float:
        """Deck girder plus superimposed dead mass [kg/m]."""
        return self.deck_material.density * self.deck_section.area + self.superimposed_mass

    @property
    def traffic_mass_per_track(self) -> float:
        """EC8 quasi-permanent traffic mass ψ_2·Q_k/g per loaded track [kg/m]."""
        return self.traffic_mass_factor * self.traffic_load / self.gravity

    def with_element_length(self, max_element_length: float) -> BridgeParameters:
        """The same bridge meshed with a different largest element length [m] (deck and
        piers)."""
        return replace(
            self, max_element_length=max_element_length, pier_element_length=max_element_length
        )

    def _problems(self) -> list[str]:
        problems = []
        if not self.spans or any(not (s > 0 and math.isfinite(s)) for s in self.spans):
            problems.append(f"spans must be positive and finite, got {self.spans!r}")
        if self.radius == 0 or math.isnan(self.radius):
            problems.append("radius must be non-zero (inf for a straight deck)")
        for label, value in (
            ("max_element_length", self.max_element_length),
            ("pier_element_length", self.pier_element_length),
            ("superimposed_gyration_radius", self.superimposed_gyration_radius + 1.0),
            ("deck E", self.deck_material.youngs_modulus),
            ("deck area", self.deck_section.area),
        ):
            if not value > 0:
                problems.append(f"{label} must be positive, got {value!r}")
        n_b = len(self.spans)
        for sup in self.supports:
            if not 0 <= sup.boundary <= n_b:
                problems.append(f"support boundary {sup.boundary} outside 0..{n_b}")
            bad = set(sup.restraints) - set(RESTRAINTS)
            if bad:
                problems.append(f"unknown restraints {sorted(bad)}; use {RESTRAINTS}")
        for pier in self.piers:
            if not 0 < pier.boundary < n_b:
                problems.append(f"pier boundary {pier.boundary} outside 1..{n_b - 1}")
            if not pier.height > 0:
                problems.append(f"pier height must be positive, got {pier.height!r}")
        if self.piers and self.pier_material is None:
            problems.append("piers need a pier_material")
        for j in self.traffic_tracks:
            if not 1 <= j <= len(self.track_offsets):
                problems.append(f"traffic track {j} is not a track (1..{len(self.track_offsets)})")
        return problems

    # -- constructors ----------------------------------------------------------------------
    @classmethod
    def from_toml(cls, path: str | Path) -> BridgeParameters:
        """Read a parameter file (layout of ``bridge_fmu/data/paper_bridge.toml``)."""
        with open(path, "rb") as fh:
            data = tomllib.load(fh)
        return cls.from_dict(data, name=Path(path).stem)

    @classmethod
    def from_dict(cls, data: dict[str, Any], name: str = "bridge") -> BridgeParameters:
        """Build from the nested dictionary of a parameter file; units are SI, angles in
        degrees where the key ends in ``_deg``."""
        try:
            geo, deck, tracks = data["geometry"], data["deck"], data["tracks"]
            pier_data = data.get("piers", {})
            pier_mat = Material(**pier_data["material"]) if pier_data else None
            piers = tuple(
                Pier(int(p["boundary"]), float(p["height"]), Section(**p["section"]))
                for p in pier_data.get("pier", [])
            )
            supports = tuple(
                Support(int(s["boundary"]), tuple(s["restraints"])) for s in data["supports"]
            )
            cracked = data.get("cracked_stiffness", {})
            traffic = data.get("traffic_mass", {})
            mesh = data.get("mesh", {})
            return cls(
                radius=float(geo["radius"]),
                spans=tuple(float(s) for s in geo["spans"]),
                azimuth0=math.radians(float(geo["azimuth0_deg"])),
                cant=float(geo["cant"]),
                deck_material=Material(**deck["material"]),
                deck_section=Section(**deck["section"]),
                superimposed_mass=float(deck["superimposed_mass"]),
                superimposed_gyration_radius=float(deck["superimposed_gyration_radius"]),
                track_offsets=tuple(float(e) for e in tracks["offsets"]),
                rail_height=float(tracks["rail_height"]),
                piers=piers,
                pier_material=pier_mat,
                pier_top_offset=float(pier_data.get("top_offset", 0.0)),
                supports=supports,
                pier_flexure_factor=float(cracked.get("pier_flexure", 0.5)),
                deck_torsion_factor=float(cracked.get("deck_torsion", 0.5)),
                max_element_length=float(mesh.get("max_element_length", 2.0)),
                pier_element_length=float(mesh.get("pier_element_length", 2.0)),
                traffic_load=float(traffic.get("load_per_track", 80.0e3)),
                traffic_mass_factor=float(traffic.get("psi2", 0.3)),
                traffic_tracks=tuple(int(j) for j in traffic.get("tracks", (1, 2))),
                gravity=float(traffic.get("gravity", 9.81)),
                name=name,
            )
        except (KeyError, TypeError) as exc:
            raise ValueError(f"{name}: malformed bridge parameter data: {exc!r}") from exc

    @classmethod
    def paper(cls) -> BridgeParameters:
        """The calibrated curved five-span bridge of Zeng & Dimitrakopoulos (see
        ``docs/bridge.md``)."""
        ref = resources.files("bridge_fmu") / "data" / "paper_bridge.toml"
        with resources.as_file(ref) as path:
            return cls.from_toml(path)

    @classmethod
    def simply_supported(
        cls,
        length: float,
        youngs_modulus: float,
        second_moment: float,
        mass_per_length: float,
        area: float = 1.0,
        max_element_length: float | None = None,
    ) -> BridgeParameters:
        """A straight single-span beam, simply supported in both bending planes and in
        torsion (fork supports), longitudinally fixed at the start only.

        The same second moment is used for vertical and lateral bending; the density is
        chosen so that the mass per length is ``mass_per_length`` [kg/m].
        """
        return cls.continuous_beam(
            (length,), youngs_modulus, second_moment, mass_per_length, area, max_element_length
        )

    @classmethod
    def continuous_beam(
        cls,
        spans: tuple[float, ...],
        youngs_modulus: float,
        second_moment: float,
        mass_per_length: float,
        area: float = 1.0,
        max_element_length: float | None = None,
    ) -> BridgeParameters:
        """A straight beam continuous over rigid point supports at every span boundary
        (vertical, lateral and torsion restrained; longitudinal only at the start)."""
        spans = tuple(float(s) for s in spans)
        fork = ("vertical", "lateral", "torsion")
        supports = [Support(0, ("longitudinal", *fork))]
        supports += [Support(i, fork) for i in range(1, len(spans) + 1)]
        section = Section(area, second_moment, second_moment, 2.0 * second_moment)
        return cls(
            radius=math.inf,
            spans=spans,
            azimuth0=0.0,
            cant=0.0,
            deck_material=Material(youngs_modulus, 0.25, mass_per_length / area),
            deck_section=section,
            superimposed_mass=0.0,
            superimposed_gyration_radius=0.0,
            track_offsets=(0.0,),
            rail_height=0.0,
            supports=tuple(supports),
            deck_torsion_factor=1.0,
            max_element_length=max_element_length or min(spans) / 20.0,
            traffic_tracks=(),
            name="continuous beam" if len(spans) > 1 else "simply supported beam",
        )
