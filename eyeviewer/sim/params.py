"""Typed, frozen, validated model parameters (MODEL.md), with their defaults.

Every numeric field carries its allowed range and unit in the dataclass field
metadata; construction validates every field and raises :class:`ParamError`
with a message naming the field, the value and what is allowed.  The same
ranges drive the CLI's error messages and the viewer's slider limits.

Parameters round-trip through plain nested dicts (and so TOML):
``Params.from_dict(p.to_dict()) == p``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, ClassVar, Mapping

from ..errors import BadInput


class ParamError(BadInput, ValueError):
    """A parameter value is invalid; the message names field, value and range."""


#: RMS sample-to-sample / STD of 1/f^alpha noise for alpha 2 and 0 (white: sqrt 2), with
#: the band eyeviewer's coloured tracker noise uses (noise.coloured_ratio computes it)
COLOURED_RATIO = (0.081, 1.4143)


def _num(default: float | None, lo: float, hi: float, unit: str, doc: str,
         optional: bool = False, integer: bool = False) -> Any:
    return field(default=default, metadata={
        "range": (lo, hi), "unit": unit, "doc": doc, "optional": optional,
        "integer": integer})


def _flag(default: bool, doc: str) -> Any:
    return field(default=default, metadata={"doc": doc, "flag": True})


def _choice(default: str, choices: tuple[str, ...], doc: str) -> Any:
    return field(default=default, metadata={"doc": doc, "choices": choices})


def _fmt(v: float) -> str:
    return f"{v:g}"


def in_range(v: float, lo: float, hi: float) -> bool:
    """``v`` is finite and in [lo, hi] (an int too large for a float is not)."""
    try:
        return math.isfinite(v) and lo <= v <= hi
    except OverflowError:
        return False


class _Group:
    """Mixin: validation of numeric and boolean fields from their metadata."""

    section: ClassVar[str] = ""

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            name = f"{self.section}.{f.name}"
            v = getattr(self, f.name)
            md = f.metadata
            if md.get("flag"):
                if not isinstance(v, bool):
                    raise ParamError(f"{name} = {v!r} is not allowed; use true or false")
                continue
            if "choices" in md:
                if v not in md["choices"]:
                    raise ParamError(f"{name} = {v!r} is not allowed; allowed: "
                                     + ", ".join(md["choices"]))
                continue
            if v is None and md.get("optional"):
                continue
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise ParamError(f"{name} = {v!r} is not a number; allowed: "
                                 f"{_fmt(md['range'][0])} to {_fmt(md['range'][1])} {md['unit']}")
            lo, hi = md["range"]
            if not in_range(v, lo, hi):
                raise ParamError(f"{name} = {v!r} is out of range; allowed: "
                                 f"{_fmt(lo)} to {_fmt(hi)} {md['unit']}".rstrip())
            if md.get("integer") and float(v) != int(v):
                raise ParamError(f"{name} = {v!r} must be a whole number")
            object.__setattr__(self, f.name, int(v) if md.get("integer") else float(v))
        self._check()

    def _check(self) -> None:
        """Cross-field checks of one group (override)."""


@dataclass(frozen=True)
class SaccadeParams(_Group):
    """Saccades on the main sequence, ``dt = d * theta + D0`` (eq. 16.1/16.2)."""
    section: ClassVar[str] = "saccade"
    d_ms_per_deg: float = _num(2.2, 0.5, 10.0, "ms/deg", "main-sequence slope d")
    d0_ms: float = _num(21.0, 0.0, 200.0, "ms", "main-sequence intercept D0")
    targeting_error: float = _num(0.1, 0.0, 1.0, "x amplitude",
                                  "SD of the landing amplitude as a fraction of the amplitude")
    duration_noise_ms: float = _num(0.01, 0.0, 10.0, "ms", "SD of the duration noise of eq. 16.2")
    stochastic: bool = _flag(True, "use eq. 16.2 (targeting error, duration noise); "
                                   "false: eq. 16.1")
    profile: str = _choice("quintic", ("quintic", "skewed"),
                           "velocity profile: the chapter's symmetric quintic, or a skewed "
                           "beta-shaped one (fast rise, slow fall) whose skew grows with amplitude")
    peak_time_large: float = _num(0.38, 0.1, 0.5, "x duration",
                                  "skewed profile: time of peak velocity of large saccades")
    skew_scale_deg: float = _num(5.0, 0.1, 50.0, "deg",
                                 "skewed profile: amplitude scale over which the skew sets in")
    peak_time_sd: float = _num(0.0, 0.0, 0.2, "x duration",
                               "skewed profile: SD of the time of peak from saccade to saccade")
    profile_shape: float = _num(6.0, 3.0, 20.0, "",
                                "skewed profile: a + b of the beta velocity (6 is the quintic's)")
    duration_sd: float = _num(0.0, 0.0, 1.0, "log units",
                              "saccade-to-saccade spread of the duration (and so of the peak "
                              "velocity): duration x exp(duration_sd z)")
    main_sequence: str = _choice("linear", ("linear", "saturating"),
                                 "linear: dt = d theta + D0; "
                                 "saturating: Vpeak = Vmax (1 - exp(-A/c))")
    vmax_deg_s: float = _num(600.0, 50.0, 1500.0, "deg/s", "saturating main sequence: Vmax")
    c_deg: float = _num(10.0, 0.5, 50.0, "deg", "saturating main sequence: amplitude constant c")


@dataclass(frozen=True)
class FixationParams(_Group):
    """Fixation durations: a family truncated to [min_s, max_s] by rejection."""
    section: ClassVar[str] = "fixation"
    family: str = _choice("truncnormal", ("truncnormal", "gamma", "lognormal", "exgauss"),
                          "duration law (mean_s, sd_s are its untruncated moments)")
    mean_s: float = _num(1.081, 0.01, 60.0, "s", "mean of the (untruncated) law")
    sd_s: float = _num(2.9016, 0.0, 60.0, "s", "SD of the (untruncated) law")
    exgauss_tau_s: float = _num(0.3, 0.0, 60.0, "s",
                                "exgauss: mean of the exponential part (of mean_s)")
    min_s: float = _num(0.1, 0.001, 60.0, "s", "shortest fixation")
    max_s: float = _num(10.0, 0.001, 600.0, "s", "longest fixation")
    latency_s: float = _num(0.2, 0.0, 5.0, "s",
                            "interactive source: delay from a new target to the saccade")

    def _check(self) -> None:
        if self.min_s >= self.max_s:
            raise ParamError(f"fixation.min_s = {self.min_s:g} must be below "
                             f"fixation.max_s = {self.max_s:g}")
        if self.family in ("gamma", "lognormal") and self.sd_s <= 0:
            raise ParamError(f"fixation.sd_s must be above 0 for the {self.family} family")
        if self.family == "exgauss" and self.exgauss_tau_s >= self.mean_s:
            raise ParamError(f"fixation.exgauss_tau_s = {self.exgauss_tau_s:g} must be below "
                             f"fixation.mean_s = {self.mean_s:g} (the Gaussian part's mean is "
                             "their difference)")


@dataclass(frozen=True)
class JitterParams(_Group):
    """Fixational (microsaccadic) jitter: white N(0, sigma) shaped by P(alpha, f0)."""
    section: ClassVar[str] = "jitter"
    enabled: bool = _flag(True, "add the jitter offset")
    alpha: float = _num(0.6, 0.0, 2.0, "", "spectral exponent of 1/f^alpha")
    f0_hz: float = _num(0.85, 0.01, 100.0, "Hz", "unity-gain frequency f0")
    sigma_deg: float = _num(0.2, 0.0, 5.0, "deg", "SD of the white input noise (12/60 deg)")
    f_lo_hz: float | None = _num(None, 1e-4, 1000.0, "Hz", "lower band edge (default f0/100)",
                                 optional=True)
    f_hi_hz: float | None = _num(None, 1e-3, 10000.0, "Hz",
                                 "upper band edge (default min(100 f0, 0.45 fs))", optional=True)


@dataclass(frozen=True)
class PupilParams(_Group):
    """Pupil unrest: ``d(t) = d0 (1 + a P(alpha, f0))`` clipped to [min_mm, max_mm]."""
    section: ClassVar[str] = "pupil"
    unrest: bool = _flag(True, "pupil unrest on")
    d0_mm: float = _num(4.0, 2.0, 8.0, "mm", "mean pupil diameter d0")
    amplitude: float = _num(0.25, 0.0, 2.0, "", "a: gain of the unit-variance-input pink noise")
    alpha: float = _num(1.6, 0.0, 2.0, "", "spectral exponent of the unrest")
    f0_hz: float = _num(0.35, 0.01, 100.0, "Hz", "unity-gain frequency of the unrest")
    min_mm: float = _num(2.0, 0.5, 10.0, "mm", "smallest diameter")
    max_mm: float = _num(8.0, 0.5, 10.0, "mm", "largest diameter")

    def _check(self) -> None:
        if self.min_mm >= self.max_mm:
            raise ParamError(f"pupil.min_mm = {self.min_mm:g} must be below "
                             f"pupil.max_mm = {self.max_mm:g}")


@dataclass(frozen=True)
class BlinkParams(_Group):
    """Blinks: truncated-normal durations, exponential intervals, fast closing."""
    section: ClassVar[str] = "blink"
    enabled: bool = _flag(True, "blinks on")
    rate_per_min: float = _num(17.0, 0.0, 120.0, "1/min", "mean blink rate")
    duration_mean_ms: float = _num(120.0, 10.0, 2000.0, "ms", "mean of the (untruncated) normal")
    duration_sd_ms: float = _num(70.0, 0.0, 2000.0, "ms", "SD of the (untruncated) normal")
    duration_min_ms: float = _num(40.0, 1.0, 2000.0, "ms", "shortest blink")
    duration_max_ms: float = _num(600.0, 1.0, 5000.0, "ms", "longest blink")
    closing_fraction: float = _num(0.4, 0.05, 0.95, "", "fraction of the blink spent closing")
    duration_family: str = _choice("truncnormal", ("truncnormal", "lognormal"),
                                   "duration law (duration_mean_ms, duration_sd_ms its moments)")
    artefact_down_deg: float = _num(0.0, 0.0, 20.0, "deg",
                                    "tracked gaze dips down by this much at full closure "
                                    "(the lid covers the pupil from above)")
    artefact_nasal_deg: float = _num(0.0, 0.0, 20.0, "deg",
                                     "tracked gaze moves nasally (-x) by this much at full closure")

    def _check(self) -> None:
        if self.duration_min_ms >= self.duration_max_ms:
            raise ParamError(f"blink.duration_min_ms = {self.duration_min_ms:g} must be below "
                             f"blink.duration_max_ms = {self.duration_max_ms:g}")


@dataclass(frozen=True)
class LidParams(_Group):
    """Eyelid-gaze coupling: the upper lid follows vertical gaze."""
    section: ClassVar[str] = "lid"
    gaze_coupling: bool = _flag(True, "upper lid follows vertical gaze")
    follow_gain: float = _num(0.8, 0.0, 1.5, "deg/deg", "lid rotation per degree of vertical gaze")


@dataclass(frozen=True)
class TrackerParams(_Group):
    """Synthetic eye-tracker noise and data loss."""
    section: ClassVar[str] = "tracker"
    enabled: bool = _flag(True, "add white tracker noise to the reported gaze")
    sigma_deg: float = _num(0.05, 0.0, 5.0, "deg", "SD of the white tracker noise")
    loss_in_blinks: bool = _flag(True, "report NaN gaze and pupil while the lids are shut")
    loss_openness: float = _num(1.0, 0.0, 1.0, "",
                                "in a blink, data are lost while the openness is below this "
                                "(1: the whole blink, the chapter)")
    noise: str = _choice("white", ("white", "coloured"),
                         "white: N(0, sigma_deg) per sample; coloured: 1/f^alpha noise set by "
                         "its RMS sample-to-sample deviation and STD (Niehorster et al. 2020)")
    rms_s2s_deg: float = _num(0.02, 0.0, 5.0, "deg",
                              "coloured noise: RMS sample-to-sample deviation (per axis)")
    std_deg: float = _num(0.02, 0.0, 5.0, "deg", "coloured noise: STD (per axis)")
    level_sd: float = _num(0.0, 0.0, 2.0, "log units",
                           "noise level varies slowly: the noise is scaled by exp(level_sd s(t)), "
                           "s a unit Ornstein-Uhlenbeck process (trackers are noisier in some "
                           "gaze directions and moments than others)")
    level_tau_s: float = _num(2.0, 0.01, 100.0, "s", "relaxation time of the noise level")
    session_level_sd: float = _num(0.0, 0.0, 2.0, "log units",
                                   "the noise level of a whole run (a participant and a "
                                   "calibration): the noise is scaled by exp(session_level_sd z), "
                                   "z ~ N(0, 1) drawn once per seed")
    resolution_deg: float = _num(0.0, 0.0, 1.0, "deg",
                                 "reported gaze is rounded to this step (EyeLink: 0.1 px); "
                                 "0: not rounded")
    dropout_rate_per_min: float = _num(0.0, 0.0, 600.0, "1/min",
                                       "random data loss besides blinks: events per minute")
    dropout_median_ms: float = _num(20.0, 1.0, 5000.0, "ms",
                                    "median duration of a data-loss event (lognormal, SD 1 "
                                    "in log units)")

    def _check(self) -> None:
        if self.noise == "coloured" and self.std_deg > 0:
            r = self.rms_s2s_deg / self.std_deg
            if not COLOURED_RATIO[0] <= r <= COLOURED_RATIO[1]:
                raise ParamError(
                    f"tracker.rms_s2s_deg / tracker.std_deg = {r:.3g} cannot be reached by "
                    f"1/f^alpha noise with alpha in [0, 2]; allowed: {COLOURED_RATIO[0]:.3g} "
                    f"to {COLOURED_RATIO[1]:.3g} (sqrt 2 is white)")


@dataclass(frozen=True)
class SamplingParams(_Group):
    """The tracker's sampling clock: periods N(1000/F, sd) ms, or a jittered grid."""
    section: ClassVar[str] = "sampling"
    rate_hz: float = _num(1000.0, 1.0, 10000.0, "Hz", "nominal sampling rate F")
    period_sd_ms: float = _num(0.5, 0.0, 100.0, "ms", "SD of the sampling period (chapter clock)")
    clock: str = _choice("chapter", ("chapter", "grid"),
                         "chapter: periods N(1000/F, sd); grid: sample k at k/F plus jitter")
    jitter_ms: float = _num(0.0, 0.0, 100.0, "ms",
                            "grid clock: SD of the timestamp jitter, clipped to a quarter "
                            "period (no interval under half a period)")


@dataclass(frozen=True)
class PsoParams(_Group):
    """Post-saccadic oscillations: the saccade overshoots, then swings back, damped."""
    section: ClassVar[str] = "pso"
    enabled: bool = _flag(False, "post-saccadic oscillations on")
    probability: float = _num(0.95, 0.0, 1.0, "", "share of saccades followed by a PSO")
    overshoot_deg: float = _num(0.15, 0.0, 5.0, "deg", "median overshoot of a 1 deg saccade")
    overshoot_exponent: float = _num(0.2, 0.0, 1.0, "",
                                     "overshoot grows as amplitude^exponent")
    overshoot_sd: float = _num(0.4, 0.0, 2.0, "log units", "lognormal spread of the overshoot")
    freq_hz: float = _num(25.0, 5.0, 100.0, "Hz", "oscillation frequency")
    damping: float = _num(0.4, 0.0, 1.0, "", "damping ratio zeta of the oscillation")
    duration_ms: float = _num(20.0, 2.0, 200.0, "ms", "length of the labelled PSO")
    tail_ms: float = _num(0.0, 0.0, 500.0, "ms",
                          "the oscillation goes on this long into the fixation, faded out "
                          "smoothly (0: faded out within the PSO)")


@dataclass(frozen=True)
class DriftParams(_Group):
    """Fixational drift: an Ornstein-Uhlenbeck walk from each fixation's landing point."""
    section: ClassVar[str] = "drift"
    enabled: bool = _flag(False, "drift on")
    diffusion_deg2_s: float = _num(0.02, 0.0, 5.0, "deg^2/s",
                                   "diffusion constant D per axis "
                                   "(MSD = 2 D t per axis at short t)")
    tau_s: float = _num(1.0, 0.01, 100.0, "s", "relaxation time of the walk")
    corner_hz: float | None = _num(None, 0.5, 500.0, "Hz",
                                   "first-order low-pass on the walk (smoother drift, steeper "
                                   "spectrum above it); default none", optional=True)
    velocity_rms_deg_s: float = _num(0.0, 0.0, 20.0, "deg/s",
                                     "persistent drift: RMS per axis of a drift velocity that "
                                     "varies slowly (an Ornstein-Uhlenbeck process), added to "
                                     "the walk; 0: off")
    velocity_tau_s: float = _num(0.2, 0.01, 10.0, "s",
                                 "persistent drift: correlation time of the drift velocity")


@dataclass(frozen=True)
class TremorParams(_Group):
    """Ocular tremor: small band-limited noise on the eye position."""
    section: ClassVar[str] = "tremor"
    enabled: bool = _flag(False, "tremor on")
    rms_deg: float = _num(0.004, 0.0, 1.0, "deg", "RMS per axis")
    f_lo_hz: float = _num(40.0, 1.0, 1000.0, "Hz", "lower band edge")
    f_hi_hz: float = _num(100.0, 2.0, 2000.0, "Hz", "upper band edge")

    def _check(self) -> None:
        if self.f_lo_hz >= self.f_hi_hz:
            raise ParamError(f"tremor.f_lo_hz = {self.f_lo_hz:g} must be below "
                             f"tremor.f_hi_hz = {self.f_hi_hz:g}")


@dataclass(frozen=True)
class MicrosaccadeParams(_Group):
    """Microsaccades in fixations: on the main sequence, aimed back at the look point."""
    section: ClassVar[str] = "microsaccade"
    enabled: bool = _flag(False, "microsaccades on")
    rate_hz: float = _num(1.0, 0.01, 10.0, "1/s", "mean rate during fixation")
    min_interval_s: float = _num(0.15, 0.0, 5.0, "s",
                                 "refractory time after any saccade (intervals are this plus "
                                 "an exponential)")
    amplitude_median_deg: float = _num(0.3, 0.01, 2.0, "deg", "median amplitude (lognormal)")
    amplitude_sd: float = _num(0.5, 0.0, 2.0, "log units", "lognormal spread of the amplitude")
    aim: float = _num(2.0, 0.0, 50.0, "",
                      "von Mises concentration of the direction about the way back to the "
                      "look point (0: any direction; large: straight back)")

    def _check(self) -> None:
        if self.min_interval_s * self.rate_hz >= 1.0:
            raise ParamError(f"microsaccade.min_interval_s = {self.min_interval_s:g} must be "
                             f"below 1 / microsaccade.rate_hz = {1 / self.rate_hz:g} s")


@dataclass(frozen=True)
class CorrectiveParams(_Group):
    """Undershooting primary saccades followed by a small corrective saccade."""
    section: ClassVar[str] = "corrective"
    enabled: bool = _flag(False, "undershoot and corrective saccades on")
    gain_mean: float = _num(0.93, 0.5, 1.0, "", "mean gain of the primary saccade")
    gain_sd: float = _num(0.04, 0.0, 0.3, "", "SD of the gain")
    probability: float = _num(0.8, 0.0, 1.0, "",
                              "probability of a corrective saccade after an undershoot")
    min_error_deg: float = _num(0.3, 0.0, 10.0, "deg",
                                "errors below this are left to fixational movements")
    latency_mean_ms: float = _num(150.0, 10.0, 1000.0, "ms", "mean latency (lognormal)")
    latency_sd_ms: float = _num(60.0, 0.0, 1000.0, "ms", "SD of the latency")


@dataclass(frozen=True)
class FreeViewParams(_Group):
    """The free-viewing source: saccades of skewed amplitude, horizontally biased."""
    section: ClassVar[str] = "freeview"
    enabled: bool = _flag(False, "free viewing is the default source (instead of random)")
    amplitude_median_deg: float = _num(5.0, 0.1, 60.0, "deg", "median amplitude (gamma law)")
    amplitude_shape: float = _num(2.0, 0.5, 20.0, "", "gamma shape of the amplitude")
    horizontal_bias: float = _num(1.0, 0.0, 20.0, "",
                                  "von Mises concentration of the direction about the "
                                  "horizontal (0: isotropic)")
    extent_x_deg: float = _num(20.0, 0.5, 90.0, "deg", "half width of the screen")
    extent_y_deg: float = _num(12.0, 0.5, 90.0, "deg", "half height of the screen")

    def _check(self) -> None:
        k = self.amplitude_shape
        # the gamma law's mean from its median (Wilson-Hilferty approximation)
        mean = self.amplitude_median_deg * k / max(k - 1.0 / 3.0 + 0.02 / k, 1e-9)
        if 2 * min(self.extent_x_deg, self.extent_y_deg) < mean:
            raise ParamError(
                f"freeview extent {self.extent_x_deg:g} x {self.extent_y_deg:g} deg (half "
                f"sizes) is too small for a mean amplitude of {mean:.3g} deg; allowed: "
                "a full size at least the mean amplitude")


@dataclass(frozen=True)
class ClockParams(_Group):
    """Simulation clocks: the event step h and the noise-process rate."""
    section: ClassVar[str] = "clock"
    h_s: float = _num(1e-4, 1e-6, 1e-2, "s", "simulation step h: event times lie on its grid")
    noise_rate_hz: float = _num(1000.0, 100.0, 20000.0, "Hz",
                                "rate of the jitter and pupil noise processes")


@dataclass(frozen=True)
class GeometryParams(_Group):
    """The look plane in front of the head."""
    section: ClassVar[str] = "geometry"
    plane_distance_m: float = _num(0.6, 0.05, 20.0, "m", "distance of the look plane")


_GROUPS: dict[str, type] = {
    "saccade": SaccadeParams, "fixation": FixationParams, "jitter": JitterParams,
    "pupil": PupilParams, "blink": BlinkParams, "lid": LidParams,
    "tracker": TrackerParams, "sampling": SamplingParams, "clock": ClockParams,
    "geometry": GeometryParams, "pso": PsoParams, "drift": DriftParams,
    "tremor": TremorParams, "microsaccade": MicrosaccadeParams,
    "corrective": CorrectiveParams, "freeview": FreeViewParams,
}
#: the parameter groups by TOML section (read-only use)
GROUPS: Mapping[str, type] = _GROUPS


@dataclass(frozen=True)
class Params:
    """All model parameters, one frozen group per model component."""
    saccade: SaccadeParams = field(default_factory=SaccadeParams)
    fixation: FixationParams = field(default_factory=FixationParams)
    jitter: JitterParams = field(default_factory=JitterParams)
    pupil: PupilParams = field(default_factory=PupilParams)
    blink: BlinkParams = field(default_factory=BlinkParams)
    lid: LidParams = field(default_factory=LidParams)
    tracker: TrackerParams = field(default_factory=TrackerParams)
    sampling: SamplingParams = field(default_factory=SamplingParams)
    clock: ClockParams = field(default_factory=ClockParams)
    geometry: GeometryParams = field(default_factory=GeometryParams)
    pso: PsoParams = field(default_factory=PsoParams)
    drift: DriftParams = field(default_factory=DriftParams)
    tremor: TremorParams = field(default_factory=TremorParams)
    microsaccade: MicrosaccadeParams = field(default_factory=MicrosaccadeParams)
    corrective: CorrectiveParams = field(default_factory=CorrectiveParams)
    freeview: FreeViewParams = field(default_factory=FreeViewParams)

    def __post_init__(self) -> None:
        for name, cls in _GROUPS.items():
            if not isinstance(getattr(self, name), cls):
                raise ParamError(f"{name} must be a {cls.__name__}")
        fs = self.clock.noise_rate_hz
        j = self.jitter
        lo, hi = jitter_band_hz(j.f0_hz, fs, j.f_lo_hz, j.f_hi_hz)
        if not lo < hi:
            raise ParamError(f"jitter band f_lo_hz = {lo:g} must be below f_hi_hz = {hi:g}")
        # Sampling periods are N(1000/F, sd) ms clipped at 1 ns: allow at most 5 % of
        # the normal below zero (sd <= nominal / 1.645), or the clip biases the rate.
        nominal_ms = 1000.0 / self.sampling.rate_hz
        if self.sampling.clock == "chapter" and self.sampling.period_sd_ms > nominal_ms / 1.645:
            raise ParamError(
                f"sampling.period_sd_ms = {self.sampling.period_sd_ms:g} is too large for "
                f"sampling.rate_hz = {self.sampling.rate_hz:g}; allowed: up to "
                f"{nominal_ms / 1.645:.3g} ms (1000/F / 1.645, so that under 5 % of the "
                f"periods would be negative)")
        if hi >= 0.5 * fs:
            raise ParamError(f"jitter.f_hi_hz = {hi:g} must be below half the noise rate "
                             f"({0.5 * fs:g} Hz)")
        if self.tremor.enabled and self.tremor.f_hi_hz >= 0.5 * fs:
            raise ParamError(f"tremor.f_hi_hz = {self.tremor.f_hi_hz:g} must be below half "
                             f"the noise rate ({0.5 * fs:g} Hz)")
        if self.pso.enabled and self.pso.duration_ms * 1e-3 >= self.fixation.min_s:
            raise ParamError(f"pso.duration_ms = {self.pso.duration_ms:g} must be shorter than "
                             f"the shortest fixation (fixation.min_s = {self.fixation.min_s:g} s)")
        if (self.sampling.clock == "grid"
                and self.sampling.jitter_ms > 1000.0 / self.sampling.rate_hz):
            raise ParamError(f"sampling.jitter_ms = {self.sampling.jitter_ms:g} is too large "
                             f"for sampling.rate_hz = {self.sampling.rate_hz:g}; allowed: up to "
                             f"one period ({1000.0 / self.sampling.rate_hz:.3g} ms)")
        plo, phi = jitter_band_hz(self.pupil.f0_hz, fs, None, None)
        if not plo < phi:
            raise ParamError(f"pupil.f0_hz = {self.pupil.f0_hz:g} is too high for "
                             f"clock.noise_rate_hz = {fs:g}")

    # --- updates -----------------------------------------------------------
    def replace(self, **changes: Any) -> "Params":
        """Return a copy with dotted-name changes, e.g. ``replace(**{"jitter.alpha": 1.0})``.

        A group name may also be given with a whole group object.
        """
        groups: dict[str, Any] = {}
        for key, value in changes.items():
            section, _, name = key.partition(".")
            if section not in _GROUPS:
                raise ParamError(f"unknown parameter group {section!r}; allowed: "
                                 + ", ".join(_GROUPS))
            if not name:
                groups[section] = value
                continue
            names = {f.name for f in dataclasses.fields(_GROUPS[section])}
            if name not in names:
                raise ParamError(f"unknown parameter {key!r}; allowed in [{section}]: "
                                 + ", ".join(sorted(names)))
            groups.setdefault(section, {})[name] = value
        out = {}
        for section, value in groups.items():
            if isinstance(value, dict):
                out[section] = dataclasses.replace(getattr(self, section), **value)
            else:
                out[section] = value
        return dataclasses.replace(self, **out)

    # --- (de)serialisation ---------------------------------------------------
    def to_dict(self) -> dict[str, dict[str, Any]]:
        """Nested dict of plain values; ``None`` (derived defaults) is left out."""
        out: dict[str, dict[str, Any]] = {}
        for name in _GROUPS:
            g = getattr(self, name)
            out[name] = {f.name: getattr(g, f.name) for f in dataclasses.fields(g)
                         if getattr(g, f.name) is not None}
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], base: "Params | None" = None) -> "Params":
        """Build from a nested dict; unknown groups or fields are an error."""
        base = base or cls()
        changes: dict[str, Any] = {}
        for section, values in data.items():
            if section not in _GROUPS:
                raise ParamError(f"unknown parameter group [{section}]; allowed: "
                                 + ", ".join(_GROUPS))
            if not isinstance(values, Mapping):
                raise ParamError(f"[{section}] must be a table of parameters")
            for name, value in values.items():
                changes[f"{section}.{name}"] = value
        return base.replace(**changes)

    def flat(self) -> dict[str, Any]:
        """``{"group.field": value}`` for every field (None included)."""
        return {f"{s}.{f.name}": getattr(getattr(self, s), f.name)
                for s in _GROUPS for f in dataclasses.fields(_GROUPS[s])}


def field_info(dotted: str) -> dict[str, Any]:
    """Metadata (range, unit, doc) of a field named ``group.field``."""
    section, _, name = dotted.partition(".")
    for f in dataclasses.fields(_GROUPS[section]):
        if f.name == name:
            return dict(f.metadata)
    raise KeyError(dotted)


def jitter_band_hz(f0_hz: float, fs_hz: float, f_lo_hz: float | None,
                   f_hi_hz: float | None) -> tuple[float, float]:
    """Band edges of a 1/f^alpha filter: defaults f0/100 and min(100 f0, 0.45 fs)."""
    lo = f0_hz / 100.0 if f_lo_hz is None else f_lo_hz
    hi = min(100.0 * f0_hz, 0.45 * fs_hz) if f_hi_hz is None else f_hi_hz
    return lo, hi
