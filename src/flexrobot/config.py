"""Robot description: TOML in, validated frozen dataclasses out (SPEC sections 1-2).

The default robot is ``data/paper_robot.toml``. A configuration file (UTF-8) must give every key (copy
the output of ``flexrobot config --show`` and edit it), except the ``[envelope]`` table, whose keys have
defaults. Each number has a physical :class:`~flexrobot.limits.Range` declared beside its field (the
schema); unknown, missing, mistyped, non-finite or out-of-range values raise
:class:`~flexrobot.errors.ConfigError` naming the key, the value and the allowed range.
"""

from __future__ import annotations

import functools
import math
import re
import tomllib
from dataclasses import MISSING, dataclass, field, fields, replace
from importlib import resources
from pathlib import Path

import numpy as np

from .errors import ConfigError
from .limits import Range, check_number

#: A robot description is 2 kB; a larger file, or a longer line, is refused before it is parsed (the TOML
#: parser's time and memory grow with the square of a dotted key's length: 20000 parts take 14 s and 1.5 GB).
MAX_FILE_BYTES = 64 * 1024
MAX_LINE_CHARS = 4096
#: Longest robot name.
MAX_NAME_CHARS = 200


def _value(low, high, unit="", *, low_open=False, high_open=False, integer=False, length=None, default=MISSING):
    """A config field with its allowed range (for a list field: of each element, ``length`` elements)."""
    allowed = Range(low, high, low_open=low_open, high_open=high_open, integer=integer, unit=unit)
    return field(default=default, metadata={"range": allowed, "length": length})


def _switch(default=MISSING):
    """A true/false config field."""
    return field(default=default, metadata={"range": None, "length": None, "switch": True})


@dataclass(frozen=True)
class LinkConfig:
    """A link of a chain: uniform rod (rigid links) or solid circular beam (driven link) (SPEC section 2).

    Attributes
    ----------
    mass_kg : float
        Mass of the link (kg).
    length_m : float
        Length between the joint axes (m).
    density_kg_m3 : float
        Density of the material (kg/m^3); with the mass and length it fixes the section.
    poisson_ratio : float
        Poisson's ratio of the material (-).
    elastic_modulus_Pa : float
        Young's modulus of the material (Pa).

    Examples
    --------
    >>> link = default_config().driven_link
    >>> link.mass_kg, link.length_m
    (1.5, 0.8)
    """

    mass_kg: float = _value(1e-3, 1e3, "kg")
    length_m: float = _value(1e-3, 10.0, "m")
    density_kg_m3: float = _value(100.0, 3e4, "kg/m^3")          # cork to osmium
    poisson_ratio: float = _value(0.0, 0.5, high_open=True)
    elastic_modulus_Pa: float = _value(1e7, 1.2e12, "Pa")        # soft polymers to diamond

    @property
    def diameter_m(self) -> float:
        """Diameter of the solid circular section, d = sqrt(4 m / (pi rho l)) (SPEC section 2).

        Examples
        --------
        >>> round(default_config().driven_link.diameter_m * 1e3, 2)   # mm
        29.52
        """
        return math.sqrt(4.0 * self.mass_kg / (math.pi * self.density_kg_m3 * self.length_m))

    @property
    def area_m2(self) -> float:
        """Area of the circular section, A = pi d^2 / 4 (m^2).

        Examples
        --------
        >>> link = default_config().driven_link
        >>> round(link.area_m2 * link.length_m * link.density_kg_m3, 6)   # = the mass (kg)
        1.5
        """
        return math.pi * self.diameter_m**2 / 4.0

    @property
    def second_moment_m4(self) -> float:
        """Second moment of area of the circular section about a diameter, I = pi d^4 / 64 (m^4).

        Examples
        --------
        >>> f"{default_config().driven_link.second_moment_m4:.3e}"
        '3.726e-08'
        """
        return math.pi * self.diameter_m**4 / 64.0

    @property
    def polar_moment_m4(self) -> float:
        """Polar moment (= torsion constant of a solid circle), J = pi d^4 / 32 (m^4).

        Examples
        --------
        >>> link = default_config().driven_link
        >>> link.polar_moment_m4 == 2 * link.second_moment_m4
        True
        """
        return math.pi * self.diameter_m**4 / 32.0

    @property
    def shear_modulus_Pa(self) -> float:
        """Shear modulus G = E / (2 (1 + nu)) (Pa).

        Examples
        --------
        >>> f"{default_config().driven_link.shear_modulus_Pa:.4e}"
        '2.6316e+10'
        """
        return self.elastic_modulus_Pa / (2.0 * (1.0 + self.poisson_ratio))


@dataclass(frozen=True)
class GeometryConfig:
    """Where the chains sit: base and platform circles and the chains' angles about the vertical axis.

    Attributes
    ----------
    base_radius_m : float
        Radius of the circle of the drive axes on the base (m).
    platform_radius_m : float
        Radius of the circle of the platform joints (m).
    chain_angles_deg : tuple of float
        Angle of each of the three chains about the vertical axis (deg).

    Examples
    --------
    >>> default_config().geometry.chain_angles_deg
    (0.0, 120.0, 240.0)
    """

    base_radius_m: float = _value(1e-3, 10.0, "m")
    platform_radius_m: float = _value(1e-3, 10.0, "m")
    chain_angles_deg: tuple = _value(-360.0, 360.0, "deg", length=3)


@dataclass(frozen=True)
class PlatformConfig:
    """The moving platform: a thin disk.

    Attributes
    ----------
    mass_kg : float
        Mass of the platform without payload (kg).
    disk_radius_m : float
        Radius of the disk, for its inertia (m).

    Examples
    --------
    >>> default_config().platform
    PlatformConfig(mass_kg=1.0, disk_radius_m=0.08)
    """

    mass_kg: float = _value(1e-3, 1e3, "kg")
    disk_radius_m: float = _value(1e-3, 10.0, "m")

    @property
    def inertia_kg_m2(self) -> np.ndarray:
        """Thin disk in the platform's x-y plane: diag(m r^2/4, m r^2/4, m r^2/2) (kg m^2).

        Examples
        --------
        >>> default_config().platform.inertia_kg_m2.diagonal()
        array([0.0016, 0.0016, 0.0032])
        """
        m, r = self.mass_kg, self.disk_radius_m
        return np.diag([m * r * r / 4.0, m * r * r / 4.0, m * r * r / 2.0])


@dataclass(frozen=True)
class PayloadConfig:
    """The payload on the platform, in units of the links' total mass (the paper's 0, 3, 5).

    Attributes
    ----------
    load_factor : float
        Payload mass / mass of the nine links (-).

    Examples
    --------
    >>> default_config().with_load(3.0).payload
    PayloadConfig(load_factor=3.0)
    """

    load_factor: float = _value(0.0, 10.0)                       # paper: 0, 3, 5


@dataclass(frozen=True)
class EnvironmentConfig:
    """The environment of the robot.

    Attributes
    ----------
    gravity_m_s2 : tuple of float
        Gravitational acceleration in the base frame (m/s^2).

    Examples
    --------
    >>> default_config().environment.gravity_m_s2
    (0.0, 0.0, -9.81)
    """

    gravity_m_s2: tuple = _value(-100.0, 100.0, "m/s^2", length=3)


@dataclass(frozen=True)
class DampingConfig:
    """Rayleigh structural damping of the flexible links, D = alpha M + beta K.

    Attributes
    ----------
    rayleigh_alpha_1_s : float
        Mass-proportional coefficient alpha (1/s).
    rayleigh_beta_s : float
        Stiffness-proportional coefficient beta (s).

    Examples
    --------
    >>> default_config().damping
    DampingConfig(rayleigh_alpha_1_s=0.0, rayleigh_beta_s=0.0001)
    """

    rayleigh_alpha_1_s: float = _value(0.0, 1e3, "1/s")
    rayleigh_beta_s: float = _value(0.0, 0.1, "s")


@dataclass(frozen=True)
class FrictionConfig:
    """Joint friction: viscous and (smoothed) Coulomb at the drives, viscous at the passive joints.

    Attributes
    ----------
    drive_viscous_Nm_s_rad : float
        Viscous friction coefficient of each drive (N m s/rad).
    drive_coulomb_Nm : float
        Coulomb friction torque of each drive (N m).
    passive_viscous_Nm_s_rad : float
        Viscous friction coefficient of each passive joint (N m s/rad).
    coulomb_smoothing_rad_s : float
        Velocity scale of the tanh that smooths the Coulomb sign (rad/s).

    Examples
    --------
    >>> default_config().friction.drive_coulomb_Nm
    0.0
    """

    drive_viscous_Nm_s_rad: float = _value(0.0, 1e3, "N m s/rad")
    drive_coulomb_Nm: float = _value(0.0, 1e3, "N m")
    passive_viscous_Nm_s_rad: float = _value(0.0, 1e3, "N m s/rad")
    coulomb_smoothing_rad_s: float = _value(1e-6, 10.0, "rad/s")


@dataclass(frozen=True)
class FemConfig:
    """The finite-element mesh of each driven link.

    Attributes
    ----------
    elements : int
        Number of beam elements per driven link (-).
    modes : int
        Number of kept modes of the modal reduction; 0 keeps the full FE model (-).
    geometric_stiffening : bool
        Include the stress stiffening of the driven links from their axial force.

    Examples
    --------
    >>> default_config().fem
    FemConfig(elements=4, modes=0, geometric_stiffening=True)
    """

    elements: int = _value(1, 64, integer=True)                 # beyond 64 a run takes hours (and GBs)
    modes: int = _value(0, 60, integer=True)                    # and at most the 6 (elements - 1) interior DOFs
    geometric_stiffening: bool = _switch()                       # stress stiffening from the axial force


@dataclass(frozen=True)
class LimitsConfig:
    """How close to a singularity a pose may come before it is refused (kinematic checks).

    Attributes
    ----------
    max_condition_number : float
        Largest condition number of the drive Jacobian (-).
    min_elbow_sine : float
        Smallest |sine| of a chain's elbow angle (-): a stretched or folded chain is singular.
    min_driven_cosine : float
        Smallest cosine of a driven link's angle to its plane (-).

    Examples
    --------
    >>> default_config().limits.max_condition_number
    50.0
    """

    max_condition_number: float = _value(1.0, 1e6)
    min_elbow_sine: float = _value(0.0, 1.0, low_open=True, high_open=True)
    min_driven_cosine: float = _value(0.0, 1.0, low_open=True, high_open=True)


@dataclass(frozen=True)
class EnvelopeConfig:
    """The physical envelope of a run (:class:`flexrobot.envelope.Envelope`): a run whose drive torque,
    platform error, tip deflection or strain energy leaves it stops as ``diverged``. The defaults are
    well above anything the paper's robot does (docs/reliability.md).

    Attributes
    ----------
    max_drive_torque_Nm : float
        Largest |drive torque| (N m).
    max_platform_error_m : float
        Largest distance of the platform centre from the desired point (m).
    max_tip_deflection_m : float
        Largest elastic deflection of a driven link's tip (m).
    max_strain_energy_J : float
        Largest elastic strain energy of the links (J).

    Examples
    --------
    >>> EnvelopeConfig().max_drive_torque_Nm
    2000.0
    """

    max_drive_torque_Nm: float = _value(0.0, 1e6, "N m", low_open=True, default=2000.0)
    max_platform_error_m: float = _value(0.0, 10.0, "m", low_open=True, default=0.5)
    max_tip_deflection_m: float = _value(0.0, 10.0, "m", low_open=True, default=0.08)
    max_strain_energy_J: float = _value(0.0, 1e9, "J", low_open=True, default=1000.0)


@dataclass(frozen=True)
class RobotConfig:
    """The whole robot description (SPEC sections 1-2); see ``data/paper_robot.toml``.

    Attributes
    ----------
    name : str
        Name of the robot (or of the variant).
    geometry : GeometryConfig
        Base and platform circles, chain angles.
    driving_link, intermediate_link, driven_link : LinkConfig
        The three links of each chain, from the base (driven by the motor) to the platform (flexible).
    platform : PlatformConfig
        The moving platform.
    payload : PayloadConfig
        The payload, in units of the links' mass.
    environment : EnvironmentConfig
        Gravity.
    damping : DampingConfig
        Rayleigh damping of the flexible links.
    friction : FrictionConfig
        Joint friction.
    fem : FemConfig
        Mesh and modal reduction of the driven links.
    limits : LimitsConfig
        Distance to singularities.
    envelope : EnvelopeConfig
        Physical envelope of a run (optional in a file).

    Examples
    --------
    >>> cfg = default_config()
    >>> cfg.name, cfg.fem.elements
    ('paper-robot', 4)
    """

    name: str
    geometry: GeometryConfig
    driving_link: LinkConfig
    intermediate_link: LinkConfig
    driven_link: LinkConfig
    platform: PlatformConfig
    payload: PayloadConfig
    environment: EnvironmentConfig
    damping: DampingConfig
    friction: FrictionConfig
    fem: FemConfig
    limits: LimitsConfig
    envelope: EnvelopeConfig = EnvelopeConfig()

    @property
    def total_link_mass_kg(self) -> float:
        """Mass of the nine links (10.8 kg for the paper robot), the unit of the payload (kg).

        Examples
        --------
        >>> round(default_config().total_link_mass_kg, 9)
        10.8
        """
        return 3.0 * (self.driving_link.mass_kg + self.intermediate_link.mass_kg + self.driven_link.mass_kg)

    @property
    def payload_mass_kg(self) -> float:
        """Mass of the payload, ``load_factor`` x the links' total mass (kg).

        Examples
        --------
        >>> round(default_config().with_load(3.0).payload_mass_kg, 9)
        32.4
        """
        return self.payload.load_factor * self.total_link_mass_kg

    @property
    def gravity(self) -> np.ndarray:
        """Gravitational acceleration as a (3,) array (m/s^2).

        Examples
        --------
        >>> default_config().gravity
        array([ 0.  ,  0.  , -9.81])
        """
        return np.asarray(self.environment.gravity_m_s2, dtype=float)

    def with_load(self, load_factor: float) -> "RobotConfig":
        """Copy with payload = ``load_factor`` x total link mass (checked against its range).

        Parameters
        ----------
        load_factor : float
            Payload mass / mass of the nine links (-).

        Examples
        --------
        >>> default_config().with_load(5.0).payload.load_factor
        5.0
        """
        payload = _build_section("payload", {"load_factor": load_factor})
        return replace(self, payload=payload)

    def with_fem(self, elements: int | None = None, modes: int | None = None,
                 geometric_stiffening: bool | None = None) -> "RobotConfig":
        """Copy with another mesh (elements per driven link), number of modes (0 = full FE) and/or
        geometric stiffening switched on or off.

        Parameters
        ----------
        elements : int, optional
            Beam elements per driven link (-); None keeps the current mesh.
        modes : int, optional
            Kept modes (-), 0 for the full FE model; None keeps the current number.
        geometric_stiffening : bool, optional
            Stress stiffening on or off; None keeps the current setting.

        Examples
        --------
        >>> default_config().with_fem(elements=2, geometric_stiffening=False).fem
        FemConfig(elements=2, modes=0, geometric_stiffening=False)
        """
        fem = _build_section("fem", {"elements": self.fem.elements if elements is None else elements,
                                     "modes": self.fem.modes if modes is None else modes,
                                     "geometric_stiffening": (self.fem.geometric_stiffening
                                                              if geometric_stiffening is None else geometric_stiffening)})
        return replace(self, fem=fem)

    def to_toml(self) -> str:
        """The configuration as a complete TOML document that :func:`load_config` reads back to an equal one.

        Examples
        --------
        >>> cfg = default_config()
        >>> cfg.to_toml().splitlines()[:4]
        ['name = "paper-robot"', '', '[geometry]', 'base_radius_m = 0.2']
        >>> config_from_dict(tomllib.loads(cfg.to_toml())) == cfg
        True
        """
        lines = [f"name = {_toml_value(self.name)}"]
        for f in fields(self):
            if f.name == "name":
                continue
            section = getattr(self, f.name)
            lines.append(f"\n[{f.name}]")
            for sf in fields(section):
                lines.append(f"{sf.name} = {_toml_value(getattr(section, sf.name))}")
        return "\n".join(lines) + "\n"


_SECTION_TYPES = {
    "geometry": GeometryConfig,
    "driving_link": LinkConfig,
    "intermediate_link": LinkConfig,
    "driven_link": LinkConfig,
    "platform": PlatformConfig,
    "payload": PayloadConfig,
    "environment": EnvironmentConfig,
    "damping": DampingConfig,
    "friction": FrictionConfig,
    "fem": FemConfig,
    "limits": LimitsConfig,
    "envelope": EnvelopeConfig,
}

#: Named variants of the default robot (SPEC section 2).
VARIANTS = {
    "paper-robot": {},
    "table2-as-printed": {"driven_link": {"elastic_modulus_Pa": 2.07e11}},
}


_TOML_ESCAPES = {'"': '\\"', "\\": "\\\\", "\b": "\\b", "\t": "\\t", "\n": "\\n", "\f": "\\f", "\r": "\\r"}


def _toml_string(text: str) -> str:
    """A TOML basic string: quote, backslash and control characters (U+0000-001F, U+007F) escaped."""
    def escape(ch):
        if ch in _TOML_ESCAPES:
            return _TOML_ESCAPES[ch]
        return f"\\u{ord(ch):04X}" if ord(ch) < 0x20 or ord(ch) == 0x7F else ch

    return '"' + "".join(escape(ch) for ch in text) + '"'


def _toml_value(v):
    if isinstance(v, (tuple, list)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return _toml_string(v)
    return repr(v)


def field_range(section_class, name: str) -> Range:
    """The allowed range of a config field (for the CLI's options).

    Parameters
    ----------
    section_class : type
        The section's dataclass, e.g. :class:`FemConfig`.
    name : str
        The field's name in that section.

    Examples
    --------
    >>> print(field_range(FemConfig, "elements"))
    [1, 64]
    """
    return next(f for f in fields(section_class) if f.name == name).metadata["range"]


def _key(name: str) -> str:
    """A key as the user wrote it, quoted if it is not a bare TOML key (so a message stays one line)."""
    return name if re.fullmatch(r"[A-Za-z0-9_-]{1,60}", name) else repr(name)[:60]


def _check_value(key, value, f):
    if f.metadata.get("switch"):
        if not isinstance(value, bool):
            raise ConfigError(f"{key} = {_short(value)}: expected true or false")
        return value
    allowed, length = f.metadata["range"], f.metadata["length"]
    if length is None:
        return check_number(key, value, allowed)
    if not isinstance(value, list) or len(value) != length:
        raise ConfigError(f"{key} = {_short(value)}: expected a list of {length} numbers, each in {allowed}")
    return tuple(check_number(f"{key}[{i}]", x, allowed) for i, x in enumerate(value))


def _short(value) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _build_section(name, data):
    cls = _SECTION_TYPES[name]
    if not isinstance(data, dict):
        raise ConfigError(f"[{name}] must be a table, got {_short(data)}")
    known = {f.name: f for f in fields(cls)}
    for key in data:
        if key not in known:
            raise ConfigError(f"unknown key {name}.{_key(key)} (known: {', '.join(known)})")
    values = {}
    for key, f in known.items():
        if key in data:
            values[key] = _check_value(f"{name}.{key}", data[key], f)
        elif f.default is MISSING:
            raise ConfigError(f"missing key {name}.{key}")
    section = cls(**values)
    if name == "fem" and section.modes > 6 * (section.elements - 1):
        raise ConfigError(f"fem.modes = {section.modes}: must be at most 6 (fem.elements - 1) = "
                          f"{6 * (section.elements - 1)}, the interior DOFs of {section.elements} elements")
    return section


def config_from_dict(data: dict, source: str = "<dict>") -> RobotConfig:
    """Validate a nested dict (as read from TOML) into a :class:`RobotConfig`.

    Parameters
    ----------
    data : dict
        Sections and keys as in ``data/paper_robot.toml``.
    source : str
        Where the dict comes from, at the start of an error message.

    Examples
    --------
    >>> data = tomllib.loads(default_config().to_toml())
    >>> config_from_dict(data).name
    'paper-robot'
    >>> data["fem"]["elements"] = 0
    >>> config_from_dict(data, source="my.toml")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    flexrobot.errors.ConfigError: my.toml: fem.elements = 0: ...
    """
    try:
        if not isinstance(data, dict):
            raise ConfigError(f"expected a table of sections, got {_short(data)}")
        for key in data:
            if key != "name" and key not in _SECTION_TYPES:
                raise ConfigError(f"unknown section or key {_key(key)} (known: name, {', '.join(_SECTION_TYPES)})")
        if "name" not in data:
            raise ConfigError("missing key name")
        name = data["name"]
        if not isinstance(name, str) or len(name) > MAX_NAME_CHARS:
            raise ConfigError(f"name = {_short(name)}: expected a string of at most {MAX_NAME_CHARS} characters")
        optional = {f.name for f in fields(RobotConfig) if f.default is not MISSING}
        sections = {}
        for section in _SECTION_TYPES:
            if section in data:
                sections[section] = _build_section(section, data[section])
            elif section not in optional:
                raise ConfigError(f"missing section [{section}]")
    except ConfigError as err:
        raise ConfigError(f"{source}: {err}") from None
    return RobotConfig(name=name, **sections)


def _default_dict() -> dict:
    text = resources.files("flexrobot").joinpath("data/paper_robot.toml").read_text()
    return tomllib.loads(text)


def default_config(variant: str = "paper-robot") -> RobotConfig:
    """The SPEC's robot, or one of its named :data:`VARIANTS` (built once per process and shared: it is immutable;
    change it with ``dataclasses.replace`` or :meth:`RobotConfig.with_load`).

    Parameters
    ----------
    variant : str
        A key of :data:`VARIANTS`.

    Examples
    --------
    >>> default_config("table2-as-printed").driven_link.elastic_modulus_Pa
    207000000000.0
    """
    if variant not in VARIANTS:
        raise ConfigError(f"unknown robot variant '{variant}' (known: {', '.join(VARIANTS)})")
    return _built_default(variant)


@functools.cache
def _built_default(variant: str) -> RobotConfig:
    """The variant's configuration, read and validated once per process (it is immutable)."""
    data = _default_dict()
    for section, values in VARIANTS[variant].items():
        data[section].update(values)
    if variant != "paper-robot":
        data["name"] = variant
    return config_from_dict(data, source=variant)


def _read_text(path: Path) -> str:
    """The file as text: UTF-8 (a BOM allowed), or ConfigError saying what it is instead."""
    try:
        size = path.stat().st_size
        if size > MAX_FILE_BYTES:
            raise ConfigError(f"{path}: {size} bytes is too large for a robot description "
                              f"(at most {MAX_FILE_BYTES} bytes)")
        data = path.read_bytes()
    except OSError as err:
        raise ConfigError(f"cannot read config file {path}: {err.strerror or err}") from None
    if data.startswith((b"\xff\xfe", b"\xfe\xff")):
        raise ConfigError(f"{path}: the file is UTF-16; save it as UTF-8")
    if b"\x00" in data:
        raise ConfigError(f"{path}: a binary file (NUL bytes), not a TOML text file")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        raise ConfigError(f"{path}: not UTF-8 (byte 0x{data[err.start]:02x} at offset {err.start}; "
                          "Latin-1?); save it as UTF-8") from None
    for number, line in enumerate(text.splitlines(), start=1):
        if len(line) > MAX_LINE_CHARS:
            raise ConfigError(f"{path}: line {number} is {len(line)} characters long (at most {MAX_LINE_CHARS} "
                              "in a robot description)")
    return text


def load_config(path_or_variant: str | Path | None = None) -> RobotConfig:
    """Load a complete TOML robot description (UTF-8), a named variant, or (None) the default robot.

    Parameters
    ----------
    path_or_variant : str or Path, optional
        A TOML file, a key of :data:`VARIANTS`, or None for the default robot.

    Examples
    --------
    >>> load_config("paper-robot") == default_config()
    True
    >>> load_config("no/such.toml")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    flexrobot.errors.ConfigError: config file no/such.toml not found (or use a variant: ...)
    """
    if path_or_variant is None:
        return default_config()
    if str(path_or_variant) in VARIANTS:
        return default_config(str(path_or_variant))
    path = Path(path_or_variant)
    if not path.is_file():
        what = "is a directory, not a file" if path.is_dir() else "not found"
        raise ConfigError(f"config file {path} {what} "
                          f"(or use a variant: {', '.join(VARIANTS)})")
    text = _read_text(path)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"{path}: not valid TOML: {err}") from None
    except RecursionError:
        raise ConfigError(f"{path}: not valid TOML for a robot: arrays or tables nested too deeply") from None
    return config_from_dict(data, source=str(path))


__all__ = [
    "RobotConfig",
    "LinkConfig",
    "EnvelopeConfig",
    "default_config",
    "load_config",
    "config_from_dict",
    "VARIANTS",
]
