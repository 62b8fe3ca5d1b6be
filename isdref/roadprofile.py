"""Measured road profiles: read a longitudinal profile, drive it at a speed, classify it
on ISO 8608.

A profile is the elevation of one or two wheel tracks against distance along the road
(m). :func:`read_profile` takes it from a CSV file, :meth:`Profile.path` samples it at the
engines' time steps for a vehicle speed (x = start + u t, linear between the measured
points), and :func:`classify_profile` fits its displacement PSD.

ISO 8608:2016 (road surface profiles, reporting of measured data) describes a profile by
its one-sided displacement PSD Gd(n) in m^3 (m^2 per cycle/m) at spatial frequency n
(cycles/m), fitted as

    Gd(n) = Gd(n0) (n / n0)^-w,   n0 = 0.1 cycles/m,                    # ISO 8608 eq. 4

over 0.011 <= n <= 2.83 cycles/m; the classes A .. H are defined for the waviness
w = 2 by Gd(n0): geometric means 16e-6 * 4^i m^3, limits at a factor 2 on either side
(:data:`CLASS_LIMITS`). The estimate here is Welch's (Hann window, half overlap, linear
trend removed per segment), averaged in one-third-octave bands (ISO 8608 annex C); each
band gives Gd(n0) as its mean PSD over the mean of (n / n0)^-w at its frequencies (exact
for a power law, without the bias of a log-average), and the bands are combined as a
geometric mean. The free fit chooses w by least squares in log(PSD).

Convention: isdref's random road (:mod:`isdref.road`) reads Gq two-sided, so its
elevation has the one-sided Gd(n0) = 2 Gq of ISO 8608. A profile of Gd(n0) is
therefore as rough as ``Road(gq=Gd(n0) / 2)``, and isdref's grade-C road
(Gq 256e-6 m^3) is an ISO 8608 profile of Gd(n0) 512e-6 m^3, on the limit between
classes C and D. :attr:`Classification.road_gq` states the match.
"""
from __future__ import annotations

import hashlib
import io
import math
import os
import tempfile
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import IsdrefError, NumericalError
from .road import N0

CLASSES = "ABCDEFGH"
CLASS_LIMITS = tuple(32e-6 * 4.0**k for k in range(7))   # m^3: A < 32e-6 <= B < 128e-6 ...
ISO_BAND = (0.011, 2.83)            # cycles/m, the spatial frequencies of ISO 8608
MIN_BANDS = 6                       # one-third-octave bands a classification needs (2 octaves)
MIN_POINTS = 64                     # samples a profile needs
MAX_POINTS = 20_000_000             # samples a synthesized profile may have (160 MB a track)
MAX_ELEVATION = 1e4                 # m: a larger |elevation| is no road
_UNITS = {"m": 1.0, "mm": 1e-3}     # column-name suffix -> metres
_OTHER_UNITS = ("km", "cm", "dm", "um", "in", "ft", "yd", "mi")   # refused, not guessed


@dataclass(frozen=True)
class Profile:
    """A longitudinal road profile on a uniform grid.

    Attributes
    ----------
    distance : ndarray, (N,)
        Distance along the road, m, uniform steps from the first measured point.
    elevation : ndarray, (tracks, N)
        Elevation of each wheel track, m.
    tracks : tuple of str
        The tracks' names (the CSV's column names).
    source : str
        Where the profile came from (a file, or how it was made).
    digest : str
        SHA-256 of the file read (or of the arrays made).
    resampled : bool
        The file's points were not uniformly spaced and were interpolated linearly onto
        this grid at their median spacing.
    """

    distance: np.ndarray = field(repr=False)
    elevation: np.ndarray = field(repr=False)
    tracks: tuple
    source: str
    digest: str
    resampled: bool = False

    @property
    def spacing(self) -> float:
        """Distance between samples, m."""
        return float(self.distance[1] - self.distance[0])

    @property
    def length(self) -> float:
        """Length of the profile, m."""
        return float(self.distance[-1] - self.distance[0])

    def track_index(self, track: int | str) -> int:
        """The row of a track given by its index or name."""
        if isinstance(track, str) and track in self.tracks:
            return self.tracks.index(track)
        if isinstance(track, (int, np.integer)) and 0 <= track < len(self.tracks):
            return int(track)
        raise IsdrefError(f"the profile has no track {track!r}; its tracks are "
                          f"{', '.join(self.tracks)}")

    def duration(self, speed: float, start: float = 0.0) -> float:
        """How long, s, a vehicle at `speed` (m/s) drives on the profile from `start` (m)."""
        return (self.length - start) / speed

    def path(self, speed: float, dt: float, n_steps: int, track: int | str = 0,
             start: float = 0.0) -> np.ndarray:
        """The road under a wheel at t_k = k dt, k = 0 .. n_steps: the track's elevation
        at x = start + u t_k, linear between samples, m.

        Raises
        ------
        IsdrefError
            A speed, step or start that is not a positive finite number (start >= 0), or a
            run longer than the profile.
        """
        for name, value in (("speed", speed), ("dt", dt)):
            if not (math.isfinite(value) and value > 0):
                raise IsdrefError(f"{name} must be a positive finite number, got {value!r}")
        if not (math.isfinite(start) and 0 <= start < self.length):
            raise IsdrefError(f"the profile's start must be in [0, {self.length:g}) m, got "
                              f"{start!r}")
        row = self.track_index(track)
        x = start + speed * dt * np.arange(n_steps + 1)          # from the first point, m
        if not x[-1] <= self.length * (1 + 1e-12):               # round-off of u dt k
            raise IsdrefError(f"the run needs {speed * dt * n_steps:g} m of road at {speed:g} m/s "
                              f"but {self.source} has {self.length - start:g} m after its start "
                              f"({self.duration(speed, start):.4g} s): shorten the run or lower "
                              "the speed")
        return np.interp(x, self.distance - self.distance[0], self.elevation[row])

    def to_dict(self) -> dict:
        """The profile's provenance and grid (SI units)."""
        return {"kind": "profile", "source": self.source, "sha256": self.digest,
                "tracks": list(self.tracks), "samples": int(self.distance.size),
                "spacing_m": self.spacing, "length_m": self.length, "resampled": self.resampled}


def read_profile(path: str | os.PathLike) -> Profile:
    """A profile from a CSV file.

    The file has a header line, then one row per measured point: the distance along the
    road, then the elevation of one or two tracks; lines starting with ``#`` are
    comments. A column name ending in ``_mm`` is in millimetres, any other in metres
    (e.g. ``distance_m,elevation_m`` or ``distance_m,left_mm,right_mm``). The distance
    must increase strictly; points that are not uniformly spaced are interpolated
    linearly onto a uniform grid at their median spacing.

    Parameters
    ----------
    path : str or path-like
        The CSV file.

    Returns
    -------
    Profile
        With the file's SHA-256 as its digest.

    Raises
    ------
    IsdrefError
        A file that is missing, not a regular file, without a header, with non-numeric,
        non-finite or too few values, or with distances that do not increase.
    """
    p = Path(path)
    if not p.exists():
        raise IsdrefError(f"road profile {str(path)!r}: no such file")
    if not p.is_file():
        raise IsdrefError(f"road profile {str(path)!r}: not a regular file")
    raw = p.read_bytes()
    try:
        text = raw.decode("utf-8-sig")                      # a byte-order mark is no data
    except UnicodeDecodeError:
        raise IsdrefError(f"road profile {str(path)!r}: not a UTF-8 text file") from None
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise IsdrefError(f"road profile {str(path)!r}: empty")
    names = [n.strip().strip('"\'').strip() for n in lines[0].split(",")]
    if len(names) not in (2, 3):
        raise IsdrefError(f"road profile {str(path)!r}: the first line must name 2 or 3 columns "
                          "(distance, then one or two tracks), e.g. distance_m,elevation_m")
    if any(_is_number(n) for n in names):
        raise IsdrefError(f"road profile {str(path)!r}: the first line must be a header of "
                          "column names, not numbers, e.g. distance_m,elevation_m")
    if not all(names) or len(set(names)) != len(names):
        raise IsdrefError(f"road profile {str(path)!r}: every column needs a name of its own, "
                          f"got {', '.join(map(repr, names))}")
    scale = np.array([_unit(n, path) for n in names])
    if len(lines) < 2:
        raise IsdrefError(f"road profile {str(path)!r}: a header and no data")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            data = np.loadtxt(io.StringIO("\n".join(lines[1:])), delimiter=",", ndmin=2)
    except ValueError as exc:
        raise IsdrefError(f"road profile {str(path)!r}: {exc}") from None
    if data.shape[1] != len(names):
        raise IsdrefError(f"road profile {str(path)!r}: {data.shape[1]} columns, the header "
                          f"names {len(names)}")
    return _profile(data.T * scale[:, None], tuple(names[1:]), str(path),
                    hashlib.sha256(raw).hexdigest())


def _unit(name, path):
    """Metres per unit of a column from its name's suffix (``_mm``; none or ``_m``: m)."""
    suffix = name.rsplit("_", 1)[-1].lower() if "_" in name else ""
    if suffix in _OTHER_UNITS:
        raise IsdrefError(f"road profile {str(path)!r}: column {name!r} is in {suffix}; isdref "
                          "reads metres (_m or no suffix) and millimetres (_mm)")
    return _UNITS.get(suffix, 1.0)


def _is_number(text):
    try:
        float(text)
    except ValueError:
        return False
    return True


def _profile(columns, tracks, source, digest):
    """A :class:`Profile` from distance and elevation columns (m), checked and made uniform."""
    x, z = columns[0], columns[1:]
    if x.size < MIN_POINTS:
        raise IsdrefError(f"road profile {source!r}: {x.size} points, at least {MIN_POINTS} needed")
    if not np.all(np.isfinite(columns)):
        bad = int(np.argwhere(~np.isfinite(columns))[0, 1])
        raise IsdrefError(f"road profile {source!r}: a value that is not a finite number in "
                          f"data row {bad + 1}")
    if not np.all(np.abs(z) <= MAX_ELEVATION):
        raise IsdrefError(f"road profile {source!r}: an elevation beyond {MAX_ELEVATION:g} m "
                          "is no road (check the units)")
    steps = np.diff(x)
    if not np.all(steps > 0):
        raise IsdrefError(f"road profile {source!r}: the distance does not increase at data "
                          f"row {int(np.argmin(steps > 0)) + 2}")
    dx = float(np.median(steps))
    uniform = bool(np.all(np.abs(steps - dx) <= 1e-6 * dx))
    if uniform:
        grid = x[0] + dx * np.arange(x.size)
        elev = z.copy()
    else:
        grid = x[0] + dx * np.arange(int(math.floor((x[-1] - x[0]) / dx)) + 1)
        elev = np.array([np.interp(grid, x, row) for row in z])
    return Profile(grid, elev, tracks, source, digest, not uniform)


def synthesize_profile(gd_n0: float, length: float = 1000.0, spacing: float = 0.1, seed: int = 0,
               waviness: float = 2.0) -> Profile:
    """A one-track profile of known ISO 8608 PSD (the sum of harmonics of ISO 8608 annex F).

    z(x) = sum_i sqrt(2 Gd(n_i) dn) cos(2 pi n_i x + phi_i) at n_i = i dn, dn = 1 / length,
    up to the Nyquist frequency, with phases phi_i uniform from
    ``numpy.random.default_rng(seed)`` (the amplitudes are exact, so the PSD of one
    realization is close to Gd).

    Parameters
    ----------
    gd_n0 : float
        Gd(n0) in m^3 (one-sided, ISO 8608).
    length : float
        Length in m; the profile is periodic over it.
    spacing : float
        Sample spacing in m (round(length / spacing) samples).
    seed : int
        Seed of the phases.
    waviness : float
        The exponent w of eq. 4.

    Returns
    -------
    Profile
        One track, ``elevation_m``.
    """
    for name, value in (("gd_n0", gd_n0), ("length", length), ("spacing", spacing),
                        ("waviness", waviness)):
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            raise IsdrefError(f"{name} must be a positive finite number, got {value!r}")
    n = int(round(length / spacing))
    if not MIN_POINTS <= n <= MAX_POINTS:
        raise IsdrefError(f"a profile of {length:g} m at {spacing:g} m has {n} samples; isdref "
                          f"makes {MIN_POINTS} to {MAX_POINTS:.0e}")
    if spacing < 1e-4:
        raise IsdrefError(f"a spacing of {spacing:g} m is below what the CSV's 1e-6 m "
                          "resolution writes faithfully (1e-4 m)")
    dn = 1.0 / (n * spacing)
    i = np.arange(1, n // 2 + 1)
    with np.errstate(all="ignore"):                      # an overflow is checked below
        amp = np.sqrt(2.0 * gd_n0 * (i * dn / N0) ** -waviness * dn)
    phase = np.random.default_rng(int(seed)).uniform(0.0, 2.0 * math.pi, i.size)
    spectrum = np.zeros(n // 2 + 1, dtype=complex)
    spectrum[1:] = 0.5 * n * amp * np.exp(1j * phase)        # irfft's scaling: sum of cosines
    if n % 2 == 0:
        spectrum[-1] = n * amp[-1] * np.cos(phase[-1])       # the Nyquist term is real
    with np.errstate(all="ignore"):
        z = np.fft.irfft(spectrum, n)
    if not np.all(np.isfinite(z)):
        raise NumericalError(f"Gd(n0) {gd_n0:g} m^3 with waviness {waviness:g} overflows at the "
                             "profile's lowest frequencies: no finite profile")
    if not np.abs(z).max() >= 1e-4:
        raise IsdrefError(f"Gd(n0) {gd_n0:g} m^3 gives elevations below 1e-4 m, which the CSV's "
                          "1e-6 m resolution cannot write faithfully")
    x = spacing * np.arange(n)
    made = (f"synthesized ISO 8608 profile (Gd(n0) {gd_n0:g} m^3, w {waviness:g}, "
            f"{n * spacing:g} m at {spacing:g} m, seed {seed})")
    digest = hashlib.sha256(np.stack([x, z]).tobytes()).hexdigest()
    return Profile(x, z[None, :], ("elevation_m",), made, digest)


def write_profile(profile: Profile, path: str | os.PathLike) -> Path:
    """Write a profile as CSV (the form :func:`read_profile` takes), metres to 1e-6 m (quantization
    noise 1e-12 / 12 m^2, far below any class's PSD). Refuses to replace an existing file.

    Parameters
    ----------
    profile : Profile
        The profile to write.
    path : str or path-like
        A file that does not exist yet.

    Returns
    -------
    Path
        The file written.
    """
    if not str(path).strip():
        raise IsdrefError("give the profile a file name")
    p = Path(path)
    if p.exists() or p.is_symlink():
        raise IsdrefError(f"{str(path)!r} exists; isdref does not replace a file: choose "
                          "another name")
    if not p.parent.is_dir():
        raise IsdrefError(f"{str(path)!r}: no folder {str(p.parent)!r}")
    header = ",".join(("distance_m",) + tuple(profile.tracks))
    rows = np.column_stack([profile.distance, profile.elevation.T])
    buf = io.StringIO()
    buf.write(f"# {profile.source}\n{header}\n")
    np.savetxt(buf, rows, delimiter=",", fmt="%.6f")
    fd, tmp = tempfile.mkstemp(dir=p.parent, prefix=f".{p.name}.", suffix=".tmp")  # our own
    try:
        with os.fdopen(fd, "w") as f:
            f.write(buf.getvalue())
        try:
            os.link(tmp, p)              # fails if the name appeared meanwhile: never replaces
        except FileExistsError:
            raise IsdrefError(f"{str(path)!r} appeared while writing; isdref does not replace "
                              "a file") from None
    finally:
        os.unlink(tmp)                   # the file mkstemp made for us, nothing else
    return p


@dataclass(frozen=True)
class Classification:
    """ISO 8608 classification of one track of a profile (module docstring).

    Attributes
    ----------
    iso_class : str
        'A' .. 'H', from `gd_n0` (w = 2, as the classes are defined).
    gd_n0 : float
        Gd(n0) in m^3 of the fit with w = 2.
    gd_n0_free, waviness : float
        Gd(n0) in m^3 and w of the fit with w free.
    scatter : float
        RMS of the bands' log10 deviations from the w = 2 line (0.1 = 26 %).
    band : tuple of float
        Spatial frequencies fitted, cycles/m.
    centres, psd : ndarray
        Band centres (cycles/m) and mean PSD per band (m^3), for plots.
    road_gq : float
        Gq of the isdref :class:`~isdref.road.Road` as rough as the profile:
        Gd(n0) / 2 (isdref reads Gq two-sided).
    track : str
    source : str
    at_bound : bool
        The free fit's w sits on its search bound (0.5 or 6): the profile is no power law
        of any w in that range.
    """

    iso_class: str
    gd_n0: float
    gd_n0_free: float
    waviness: float
    scatter: float
    band: tuple
    centres: np.ndarray = field(repr=False)
    psd: np.ndarray = field(repr=False)
    road_gq: float = 0.0
    track: str = ""
    source: str = ""
    at_bound: bool = False

    def to_dict(self) -> dict:
        """Every value of the classification (SI units)."""
        return {"iso_class": self.iso_class, "gd_n0": self.gd_n0, "gd_n0_free": self.gd_n0_free,
                "waviness": self.waviness, "scatter_log10": self.scatter,
                "band_cycles_per_m": list(self.band), "n0": N0,
                "bands": {"centre_cycles_per_m": self.centres.tolist(),
                          "psd_m3": self.psd.tolist()},
                "road_gq": self.road_gq, "track": self.track, "source": self.source,
                "waviness_at_bound": self.at_bound}

    def to_text(self) -> str:
        """A short report."""
        return "\n".join([
            f"{self.source}, track {self.track}: ISO 8608 class {self.iso_class}",
            f"  Gd(n0) = {self.gd_n0:.4g} m^3 at n0 = {N0:g} cycles/m (w = 2, scatter "
            f"{self.scatter:.3f} dex over {len(self.centres)} third-octave bands, "
            f"{self.band[0]:.3g}-{self.band[1]:.3g} cycles/m)",
            f"  free fit: Gd(n0) = {self.gd_n0_free:.4g} m^3, waviness w = {self.waviness:.3f}"
            + (" (at the fit's bound: w lies outside 0.5-6)" if self.at_bound else ""),
            f"  as rough as isdref's Road(gq={self.road_gq:.4g}) (isdref reads Gq two-sided: "
            "Gd = 2 Gq)"])


def iso_class(gd_n0: float) -> str:
    """The ISO 8608 class 'A' .. 'H' of Gd(n0) in m^3 (w = 2)."""
    if not (math.isfinite(gd_n0) and gd_n0 > 0):
        raise IsdrefError(f"Gd(n0) must be a positive finite number, got {gd_n0!r}")
    return CLASSES[int(np.searchsorted(CLASS_LIMITS, gd_n0, side="right"))]


def classify_profile(profile: Profile, track: int | str = 0) -> Classification:
    """Classify one track of a profile on ISO 8608 (module docstring).

    Parameters
    ----------
    profile : Profile
        The profile, one or two tracks.
    track : int or str
        The track's index or name.

    Returns
    -------
    Classification
        Class, Gd(n0) with w = 2 and with w free, the band PSDs, the matching isdref Gq.

    Raises
    ------
    IsdrefError
        A profile too short or too coarse for two octaves of ISO 8608's band.
    """
    with np.errstate(all="ignore"):
        return _classify(profile, profile.track_index(track))


def _classify(profile, row):
    """:func:`classify_profile` of track `row`."""
    from scipy import optimize, signal
    z, dx = profile.elevation[row], profile.spacing
    nseg = _segment(z.size, dx)
    n, P = signal.welch(z, fs=1.0 / dx, window="hann", nperseg=nseg, noverlap=nseg // 2,
                        detrend="linear", scaling="density")
    lo, hi = max(ISO_BAND[0], 4.0 / (nseg * dx)), min(ISO_BAND[1], 0.25 / dx)
    bands = _bands(n, lo, hi)
    if len(bands) < MIN_BANDS:
        raise IsdrefError(f"{profile.source}: {profile.length:g} m at {dx:g} m resolves "
                          f"{lo:.3g}-{hi:.3g} cycles/m, {len(bands)} third-octave band(s); an "
                          f"ISO 8608 classification needs {MIN_BANDS} (two octaves) within "
                          f"{ISO_BAND[0]}-{ISO_BAND[1]} cycles/m: use a longer or finer profile")
    psd = np.array([P[b].mean() for b in bands])
    if not np.all(np.isfinite(psd)):
        raise NumericalError(f"{profile.source}: the PSD of track {profile.tracks[row]} "
                             "overflows double precision")
    if not np.all(psd > 0):
        raise IsdrefError(f"{profile.source}: track {profile.tracks[row]} is flat in a band "
                          "of ISO 8608's range: there is nothing to classify")

    weight = np.array([b.size for b in bands], dtype=float)    # a band's log-PSD variance
    weight /= weight.sum()                                      # falls as 1 / its bins

    def fit(w):
        logs = np.log(psd) - np.log([np.mean((n[b] / N0) ** -w) for b in bands])
        return weight @ logs, logs                                # log Gd(n0), per band

    log_g2, dev = fit(2.0)
    res = optimize.minimize_scalar(lambda w: weight @ (fit(w)[1] - fit(w)[0]) ** 2,
                                   bounds=(0.5, 6.0), method="bounded",
                                   options={"xatol": 1e-6})
    gd = math.exp(log_g2)
    return Classification(iso_class(gd), gd, math.exp(fit(res.x)[0]), float(res.x),
                          float(np.sqrt(weight @ (dev - log_g2) ** 2) / math.log(10)),
                          (float(n[bands[0]][0]), float(n[bands[-1]][-1])),
                          np.array([math.sqrt(n[b][0] * n[b][-1]) for b in bands]), psd,
                          gd / 2.0, profile.tracks[row], profile.source,
                          bool(min(res.x - 0.5, 6.0 - res.x) < 1e-3))


def _segment(size, dx):
    """Welch's segment length: a power of two long enough to resolve ISO 8608's lowest
    frequency four bins up, and short enough for at least three half-overlapping segments."""
    want = 2 ** math.ceil(math.log2(4.0 / (ISO_BAND[0] * dx)))
    have = 2 ** math.floor(math.log2(size / 2))
    return int(max(16, min(want, have)))


def _bands(n, lo, hi):
    """Index arrays of the one-third-octave bands (centres n0 2^(k/3), edges 2^(+-1/6))
    lying inside [lo, hi] that hold at least one frequency of `n`."""
    out = []
    for k in range(math.floor(3 * math.log2(lo / N0)), math.ceil(3 * math.log2(hi / N0)) + 1):
        a, b = N0 * 2 ** ((k - 0.5) / 3), N0 * 2 ** ((k + 0.5) / 3)
        if a >= lo and b <= hi:
            idx = np.flatnonzero((n >= a) & (n < b))
            if idx.size:
                out.append(idx)
    return out


@dataclass(frozen=True)
class MeasuredRoad:
    """A profile driven at a constant speed, the road of a run in place of a random one.

    Every engine samples it through :meth:`path` (in place of :class:`~isdref.road.Road`).

    Parameters
    ----------
    profile : Profile
        The measured profile.
    speed : float
        Vehicle speed u, m/s.
    track : int or str
        The profile's track under a quarter car (index or name).
    start : float
        Distance into the profile where the run starts, m.
    """

    profile: Profile
    speed: float = 20.0
    track: int | str = 0
    start: float = 0.0

    def __post_init__(self):
        if not (isinstance(self.speed, (int, float)) and math.isfinite(self.speed)
                and self.speed > 0):
            raise IsdrefError(f"road speed must be a positive finite number, got {self.speed!r}")
        self.profile.track_index(self.track)
        if not (math.isfinite(self.start) and 0 <= self.start < self.profile.length):
            raise IsdrefError(f"the profile's start must be in [0, {self.profile.length:g}) m, "
                              f"got {self.start!r}")

    def path(self, n_steps: int, dt: float, track: int | str | None = None,
             before: float = 0.0) -> np.ndarray:
        """The road at t_k = k dt - before, k = 0 .. n_steps (m): :meth:`Profile.path` from
        ``start - speed * before``."""
        start = self.start - self.speed * before
        if not start >= -1e-9 * self.profile.length:
            raise IsdrefError(f"the rear wheels need {self.speed * before:.3g} m of profile "
                              f"before the start; start the run at least that far in (start "
                              f"{self.start:g} m)")
        return self.profile.path(self.speed, dt, n_steps, self.track if track is None else track,
                                 max(start, 0.0))

    def describe(self) -> str:
        """One line for messages."""
        return (f"measured road {self.profile.source} (track {self.track}) at "
                f"{self.speed:g} m/s from {self.start:g} m")

    def to_dict(self) -> dict:
        """The profile's provenance, the speed, track and start, and its ISO 8608 class
        (or why it has none)."""
        try:
            iso = classify_profile(self.profile, self.track).to_dict()
            iso.pop("bands")
        except IsdrefError as exc:
            iso = {"unclassified": str(exc)}
        return {**self.profile.to_dict(), "speed": self.speed, "track": self.track,
                "start_m": self.start, "iso8608": iso}
