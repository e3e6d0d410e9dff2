"""The report's headline findings, each computed from the data as a checked predicate.

A finding is a small function of a :class:`~fwmr_drake.app.report.Reproduction` that returns
a :class:`Finding`: the claim (a sentence that does not depend on the outcome), whether
it holds, and the evidence (the numbers that decide it). A finding whose data the
reproduction lacks (a plant or a study that was not run) returns ``None``. The report
prints the findings as they come out, so its text cannot contradict its numbers.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Callable

import numpy as np

from fwmr_drake.core.bounds import lyapunov, settling_time_bound
from fwmr_drake.core.cases import ASYMPTOTIC_ALPHA, CASES, FINITE_TIME_ALPHA
from fwmr_drake.core.control_law import ControlGains
from fwmr_drake.core.metrics import SETTLING_THRESHOLD
from fwmr_drake.core.observer import DEFAULT_TIME_CONSTANT_SAMPLES
from fwmr_drake.studies.base import REAL_WHEEL_THRESHOLDS, band
from fwmr_drake.viz.tables import format_seconds

PAPER_RECOMMENDED_ALPHA = (0.6, 0.8)
BOUND_DIGITS = 5e-5        # the paper prints T to 4 decimals: half a unit of the last
SETTLING_TOLERANCE = 0.1   # "reproduces the paper's settling time" within 10%


@dataclass(frozen=True)
class Finding:
    """A claim, whether the data bear it out, and the numbers that decide it."""

    claim: str
    holds: bool
    evidence: str

    def markdown(self) -> str:
        verdict = "holds" if self.holds else "does not hold"
        return f"{self.claim}: **{verdict}**. {self.evidence}"


# --------------------------------------------------------------------------- helpers


def v0(config) -> float:
    """V0 = (|e(0)|^2 + |z2(0)|^2) / 2 of a run."""
    return float(lyapunov(config.initial_error, config.initial_z2))


def v0_for_bound(bound: float, gains: ControlGains) -> float:
    """The V0 that gives the time bound ``bound`` (inverse of eq. ``time``): T grows as
    V0^(1 - beta), so V0 = (T / T(V0 = 1))^(1 / (1 - beta))."""
    beta = 0.5 * (1.0 + gains.alpha)
    return (bound / settling_time_bound(1.0, gains)) ** (1.0 / (1.0 - beta))


def fine_periods(sampling, alpha: float = FINITE_TIME_ALPHA) -> list[float]:
    """The periods of the sampling study at which z2's band is within 1e-6 for
    ``alpha`` (none if the study has no such alpha)."""
    if alpha not in sampling.study.alphas:
        return []
    column = sampling.study.alphas.index(alpha)
    return [p for p, band in zip(sampling.study.periods, sampling.band_z2[:, column])
            if band <= SETTLING_THRESHOLD]


def periods_text(periods) -> str:
    return ", ".join("continuous" if p == 0 else f"{p * 1e3:g} ms" for p in periods) or "none"


def _ratio(numerator, denominator) -> str:
    if numerator is None or denominator is None or not denominator:
        return "-"
    return f"{numerator / denominator:.1f}x"


def _index(values, value):
    """The position of ``value`` in ``values``, or None."""
    values = list(np.asarray(values, dtype=float))
    return values.index(value) if value in values else None


def _from_study(name: str):
    """Make ``predicate(study)`` a predicate on the report: it gets the report's study
    ``name``, and the finding is None when the report did not run that study."""
    def decorate(predicate: Callable) -> Callable[["Reproduction"], Finding | None]:
        @functools.wraps(predicate)
        def finding(rep: "Reproduction") -> Finding | None:
            study = rep.studies.get(name)
            return None if study is None else predicate(study)
        return finding
    return decorate


def _strictly_increasing(values) -> bool:
    values = np.asarray(values, dtype=float)
    return bool(np.all(np.diff(values) > 0.0))


# --------------------------------------------------------------------------- the cases


def bound_of_case1(rep: "Reproduction") -> Finding | None:
    run = rep.run("case1", "planar", FINITE_TIME_ALPHA)
    if run is None:
        return None
    paper = CASES["case1"].paper
    ours = run.metrics.bound_T
    return Finding(f"Case 1's guaranteed bound T is the paper's {paper.bound_T:.4f} s",
                   abs(ours - paper.bound_T) < BOUND_DIGITS,
                   f"Ours is {ours:.4f} s with alpha = {run.config.gains.alpha:g} and "
                   "K_eta = K_z = diag(2, 2, 1).")


def bound_of_case2(rep: "Reproduction") -> Finding | None:
    run = rep.run("case2", "planar", FINITE_TIME_ALPHA)
    if run is None:
        return None
    paper = CASES["case2"].paper
    ours = run.metrics.bound_T
    needed = v0_for_bound(paper.bound_T, run.config.gains)
    return Finding(f"Case 2's printed initial errors give the printed bound "
                   f"{paper.bound_T:.4f} s", abs(ours - paper.bound_T) < BOUND_DIGITS,
                   f"They give {ours:.4f} s: V0 = {v0(run.config):.4f}, where the printed "
                   f"bound needs V0 = {needed:.4f} (a squared norm "
                   f"{2 * (v0(run.config) - needed):+.3f} off).")


def settles_within_bound(rep: "Reproduction") -> Finding | None:
    run = rep.run("case1", "planar", FINITE_TIME_ALPHA)
    if run is None:
        return None
    m = run.metrics
    return Finding("In Case 1 the finite-time e settles (1e-6) within the bound T",
                   m.settling_time_eta is not None and m.settling_time_eta <= m.bound_T,
                   f"It settles at {format_seconds(m.settling_time_eta)} against "
                   f"T = {format_seconds(m.bound_T)} (0.01 s sampled control).")


def paper_settling_time(rep: "Reproduction") -> Finding | None:
    run = rep.run("case1", "planar", FINITE_TIME_ALPHA)
    if run is None:
        return None
    paper = CASES["case1"].paper.settling_time_eta
    ours = run.metrics.settling_time_eta
    holds = ours is not None and abs(ours - paper) <= SETTLING_TOLERANCE * paper
    difference = "" if ours is None else f" ({(ours - paper) / paper:+.1%})"
    return Finding(f"Case 1's finite-time settling of e reproduces the paper's {paper} s "
                   f"within {SETTLING_TOLERANCE:.0%}", holds,
                   f"Ours is {format_seconds(ours)}{difference}.")


def finite_time_is_faster(rep: "Reproduction") -> Finding | None:
    finite = rep.run("case1", "planar", FINITE_TIME_ALPHA)
    slow = rep.run("case1", "planar", ASYMPTOTIC_ALPHA)
    if finite is None or slow is None:
        return None
    ft, asym = finite.metrics.settling_time_eta, slow.metrics.settling_time_eta
    paper = CASES["case1"].paper
    return Finding("In Case 1 the finite-time law settles e faster than the asymptotic "
                   "one", ft is not None and (asym is None or ft < asym),
                   f"{format_seconds(ft)} against {format_seconds(asym)}: a speed-up of "
                   f"{_ratio(asym, ft)} (paper {paper.settling_time_eta} s against "
                   f"{paper.asymptotic_settling_time_eta} s, "
                   f"{_ratio(paper.asymptotic_settling_time_eta, paper.settling_time_eta)}).")


def z2_settles_under_sampling(rep: "Reproduction") -> Finding | None:
    runs = [rep.run(case, "planar", FINITE_TIME_ALPHA) for case in ("case1", "case2")]
    if None in runs:
        return None
    bands = ", ".join(f"{run.config.case} {format_seconds(run.metrics.settling_time_z2)} "
                      f"(final band {run.metrics.steady_band_z2:.1e})" for run in runs)
    evidence = f"Finite-time z2 settling: {bands}."
    sampling = rep.studies.get("sampling")
    if sampling is not None:
        evidence += (f" At alpha = {FINITE_TIME_ALPHA:g} z2 ends within 1e-6 only with: "
                     f"{periods_text(fine_periods(sampling))} (sampling study).")
    return Finding("z2 reaches the paper's 1e-6 under the 0.01 s sampled controller, in "
                   "Cases 1 and 2",
                   all(run.metrics.settling_time_z2 is not None for run in runs), evidence)


def finite_time_needs_less_effort(rep: "Reproduction") -> Finding | None:
    pairs, texts = [], []
    for case in ("case1", "case2"):
        finite = rep.run(case, "planar", FINITE_TIME_ALPHA)
        slow = rep.run(case, "planar", ASYMPTOTIC_ALPHA)
        if finite is None or slow is None:
            return None
        paper = CASES[case].paper
        ours = (sum(finite.metrics.tv_tau_bar), sum(slow.metrics.tv_tau_bar))
        pairs.append(ours)
        texts.append(f"{case} ours {ours[0]:.1f} against {ours[1]:.1f} (paper "
                     f"{sum(paper.tv_tau_bar):.1f} against "
                     f"{sum(paper.asymptotic_tv_tau_bar):.1f})")
    return Finding("The finite-time law needs less control effort (TV of tau_bar, summed) "
                   "than the asymptotic one, in Cases 1 and 2",
                   all(ft < asym for ft, asym in pairs), "; ".join(texts) + ".")


def gazebo_pipeline_settles(rep: "Reproduction") -> Finding | None:
    finite = rep.run("case1", "gazebo", FINITE_TIME_ALPHA)
    slow = rep.run("case1", "gazebo", ASYMPTOTIC_ALPHA)
    if finite is None or slow is None:
        return None
    evidence = (f"Finite time: {format_seconds(finite.metrics.settling_time_eta)} (final "
                f"band {finite.metrics.steady_band_eta:.0e}); asymptotic: "
                f"{format_seconds(slow.metrics.settling_time_eta)}.")
    rebased = rep.run("case1", "gazebo-rebased", ASYMPTOTIC_ALPHA)
    if rebased is not None:
        evidence += (" Re-basing the Euler step on the measured velocity "
                     f"(`gazebo-rebased`) ends {np.linalg.norm(rebased.e[-1]):.2f} m off "
                     "(asymptotic law).")
    return Finding("On the Gazebo-equivalent pipeline (the paper's set-up) Case 1's "
                   "finite-time e reaches 1e-6",
                   finite.metrics.settling_time_eta is not None, evidence)


def planar_model_carries_over(rep: "Reproduction") -> Finding | None:
    planar = rep.run("case1", "planar", FINITE_TIME_ALPHA)
    multibody = rep.run("case1", "multibody", FINITE_TIME_ALPHA)
    if planar is None or multibody is None:
        return None
    ours, reference = (run.metrics.settling_time_eta for run in (multibody, planar))
    holds = (ours is not None and reference is not None
             and abs(ours - reference) <= SETTLING_TOLERANCE * reference)
    return Finding("The planar model and its cancellation carry over to the MultibodyPlant "
                   f"robot: Case 1's finite-time e settles within {SETTLING_TOLERANCE:.0%} "
                   "of the planar time", holds,
                   f"Multibody {format_seconds(ours)}, planar {format_seconds(reference)}.")


# --------------------------------------------------------------------------- the studies


@_from_study("alpha")
def bound_grows_with_alpha(sweep) -> Finding | None:
    order = np.argsort(sweep.alphas)
    finite = [(a, t) for a, t in zip(sweep.alphas[order], sweep.bound_T[order])
              if np.isfinite(t)]
    return Finding("The bound T grows with alpha (fig:alphaT)",
                   len(finite) > 1 and _strictly_increasing([t for _, t in finite]),
                   ", ".join(f"alpha {a:.3g}: {t:.2f} s" for a, t in finite) + ".")


@_from_study("alpha")
def recommended_alphas_settle(sweep) -> Finding | None:
    low, high = PAPER_RECOMMENDED_ALPHA
    inside = [(a, s) for a, s in zip(sweep.alphas, sweep.settling_eta) if low <= a <= high]
    if not inside:
        return None
    settled = [a for a, s in inside if np.isfinite(s)]
    failed = [a for a, s in inside if not np.isfinite(s)]
    evidence = (f"Of the swept alphas in [{low:g}, {high:g}], "
                f"{', '.join(f'{a:.3g}' for a in settled) or 'none'} settle and "
                f"{', '.join(f'{a:.3g}' for a in failed) or 'none'} do not.")
    return Finding(f"Every alpha of the paper's recommended {low:g} to {high:g} settles e "
                   "to 1e-6 under the 0.01 s sampled controller", not failed, evidence)


@_from_study("alpha")
def effort_rises_with_alpha(sweep) -> Finding | None:
    if len(sweep.alphas) < 2:
        return None
    order = np.argsort(sweep.alphas)
    tv = sweep.tv_total[order]
    lowest = sweep.alphas[order][int(np.nanargmin(tv))]
    return Finding("The control effort (TV) rises with alpha, smallest at the lowest alpha "
                   "(fig:alphaTV)", _strictly_increasing(tv),
                   f"TV is smallest at alpha = {lowest:.3g}; it is "
                   f"{tv[0]:.1f} at alpha = {sweep.alphas[order][0]:.3g} and "
                   f"{tv[-1]:.1f} at alpha = {sweep.alphas[order][-1]:.3g}.")


@_from_study("alpha")
def upsilon_falls_with_alpha(sweep) -> Finding | None:
    if len(sweep.alphas) < 2:
        return None
    order = np.argsort(sweep.alphas)
    return Finding("The disturbance bound Upsilon falls as alpha rises (fig:robust2)",
                   _strictly_increasing(-sweep.upsilon[order]),
                   f"Upsilon(0.1, 0.1) from {sweep.upsilon[order][0]:.3f} at alpha = "
                   f"{sweep.alphas[order][0]:.3g} to {sweep.upsilon[order][-1]:.3f} at "
                   f"alpha = {sweep.alphas[order][-1]:.3g}.")


@_from_study("gains")
def bound_falls_with_gains(surface) -> Finding | None:
    bound = surface.bound_T
    holds = bool(np.all(np.diff(bound, axis=0) <= 0.0) and np.all(np.diff(bound, axis=1) <= 0.0))
    return Finding("The bound T falls as either gain rises (fig:3dmesh)", holds,
                   f"T from {np.nanmax(bound):.2f} s to {np.nanmin(bound):.2f} s over "
                   f"lambda in [{min(surface.study.lambdas_eta):g}, "
                   f"{max(surface.study.lambdas_eta):g}].")


@_from_study("gains")
def effort_rises_with_gains(surface) -> Finding | None:
    if surface.tv_total.shape[0] != surface.tv_total.shape[1]:
        return None
    diagonal = np.diag(surface.tv_total)
    return Finding("The control effort (TV) rises with the gains along lambda_1 = lambda_2 "
                   "(the trade-off of fig:tradeoff)", _strictly_increasing(diagonal),
                   f"TV from {diagonal[0]:.1f} to {diagonal[-1]:.1f} along the diagonal; "
                   f"over the whole grid from {np.nanmin(surface.tv_total):.1f} to "
                   f"{np.nanmax(surface.tv_total):.1f}.")


@_from_study("gains")
def every_gain_settles(surface) -> Finding | None:
    never = ~np.isfinite(surface.settling_eta)
    l1, l2 = np.meshgrid(surface.study.lambdas_eta, surface.study.lambdas_z, indexing="ij")
    evidence = f"{int(never.sum())} of {never.size} runs never settle"
    if never.any():
        evidence += (f"; the smallest min(lambda_1, lambda_2) among them is "
                     f"{np.min(np.minimum(l1, l2)[never]):g}")
    return Finding("Every gain of the surface settles e to 1e-6 under the sampled law, so "
                   "the measured time can follow T", not never.any(), evidence + ".")


@_from_study("disturbance")
def corollary_holds(rob) -> Finding | None:
    parts = [f"alpha = {a:g}: {f:.0%} of {rob.study.samples} (worst final ||z2|| "
             f"{rob.final_norm_z2[i].max():.3f} = {rob.final_norm_z2[i].max() / rob.study.delta_z:.2f} D_z)"
             for i, (a, f) in enumerate(zip(rob.study.alphas, rob.fraction_inside))]
    return Finding("Constant disturbances within each alpha's own Upsilon end in N "
                   "(the corollary, eq. normbound)", bool(np.all(rob.inside)),
                   "Inside N at the end: " + "; ".join(parts) + ".")


@_from_study("disturbance_common")
def finite_time_is_more_robust(common) -> Finding | None:
    ft = _index(common.study.alphas, FINITE_TIME_ALPHA)
    asym = _index(common.study.alphas, ASYMPTOTIC_ALPHA)
    if ft is None or asym is None:
        return None
    inside, worst = common.fraction_inside, common.final_norm_e.max(axis=1)
    return Finding(f"Against the same disturbances (||tau_bar_d|| <= {common.upsilon[ft]:.2f}) "
                   f"finite time (alpha = {FINITE_TIME_ALPHA:g}) ends inside N at least as "
                   "often as the asymptotic law, with a smaller worst final ||e||",
                   bool(inside[ft] >= inside[asym] and worst[ft] < worst[asym]),
                   f"Inside N: {inside[ft]:.0%} against {inside[asym]:.0%}; worst final "
                   f"||e|| {worst[ft]:.3f} against {worst[asym]:.3f}.")


@_from_study("mismatch")
def inertia_matters_more(mismatch) -> Finding | None:
    try:
        mass, inertia = mismatch.matched()
    except ValueError:   # the grid lacks the matched model
        return None
    parts, holds = [], True
    for a, alpha in enumerate(mismatch.study.alphas):
        errors = mismatch.tail_max_norm_e[a]
        by_mass, by_inertia = errors[:, inertia].max(), errors[mass, :].max()
        holds &= bool(by_inertia > by_mass)
        parts.append(f"alpha = {alpha:g}: worst tail ||e|| {by_inertia:.1e} m over the "
                     f"inertia factors, {by_mass:.1e} m over the mass factors (matched "
                     f"{errors[mass, inertia]:.1e} m)")
    return Finding(f"In {mismatch.study.case}, a wrong yaw inertia in the controller costs "
                   "more tracking than a wrong mass (up to 20% off)", holds,
                   "; ".join(parts) + ".")


HEADLINE: tuple[Callable[["Reproduction"], Finding | None], ...] = (
    bound_of_case1, bound_of_case2, settles_within_bound, paper_settling_time,
    finite_time_is_faster, z2_settles_under_sampling, finite_time_needs_less_effort,
    recommended_alphas_settle, corollary_holds, finite_time_is_more_robust,
    gazebo_pipeline_settles, planar_model_carries_over, inertia_matters_more)
GAIN_SURFACE = (bound_falls_with_gains, effort_rises_with_gains, every_gain_settles)
ALPHA_SWEEP = (bound_grows_with_alpha, effort_rises_with_alpha, upsilon_falls_with_alpha)


def evaluate(rep: "Reproduction", predicates) -> list[Finding]:
    """The findings of ``predicates`` that the reproduction has the data for."""
    return [finding for finding in (predicate(rep) for predicate in predicates)
            if finding is not None]


# --------------------------------------------------------------------------- issue 14

PLAIN_LAW = ("explicit", "none")             # the paper's law
IMPLICIT_LAW = ("implicit", "none")          # its implicit discretization alone
OBSERVER_LAW = ("implicit", "dob")           # the implicit law cancelling the observer
DETENT_CANCELLED = 100.0   # "cancels the detent": Case 1's band this many times narrower
SAME_SETTLING = 0.05       # the observer "leaves the settling" within this fraction
SAME_PEAK_TORQUE = 0.05    # ... and the peak wheel torque within this fraction
PROTOTYPE_TV_RISE = 4.0    # the prototype's TV rose 2 to 4 times on roller wheels
CASE2_YAW_FLOOR = 1e-4     # the prototype's Case 2 floor on 12 rollers is 3e-4 rad
SETTLING_BANDS = (1e-3, 1e-4)   # the settling times the observer should leave alone


def _real_wheels(rep: "Reproduction", *laws):
    """The real-wheel study, if it ran with every law of ``laws``."""
    effects = rep.studies.get("real_wheels")
    if effects is None or any(law not in effects.study.laws for law in laws):
        return None
    return effects


def _wheel_label(effects, wheel: int) -> str:
    return "ideal wheel" if wheel == 0 else f"{effects.study.roller_counts[wheel - 1]} rollers"


def _settling(run: dict, threshold: float):
    """A real-wheel run's settling time into ``threshold`` (None: never or failed)."""
    if run["failed_at"] is not None:
        return None
    return run["settling_eta_bands"][REAL_WHEEL_THRESHOLDS.index(threshold)]


def observer_cancels_the_detent(rep: "Reproduction") -> Finding | None:
    effects = _real_wheels(rep, PLAIN_LAW, OBSERVER_LAW)
    if effects is None or "case1" not in effects.study.cases or not effects.study.roller_counts:
        return None
    ratios, parts = [], []
    for wheel in range(1, len(effects.study.wheels)):
        plain, observed = (band(effects.run("case1", wheel, law))
                           for law in (PLAIN_LAW, OBSERVER_LAW))
        ratio = plain / observed if observed > 0.0 else np.inf
        ratios.append(ratio)
        parts.append(f"{_wheel_label(effects, wheel)}: {plain:.1e} against {observed:.1e} "
                     f"({ratio:.1e}x)")
    return Finding(f"On explicit rollers the implicit law with the observer ends Case 1 in "
                   f"a band at least {DETENT_CANCELLED:g} times narrower than the paper's "
                   "law", bool(np.all(np.array(ratios) >= DETENT_CANCELLED)),
                   "Max |e_i| over the last "
                   f"{effects.study.tail_seconds:g} s: " + "; ".join(parts) + ".")


def paper_law_stalls_in_the_detent(rep: "Reproduction") -> Finding | None:
    effects = _real_wheels(rep, PLAIN_LAW)
    if effects is None or "case1" not in effects.study.cases or not effects.study.roller_counts:
        return None
    holds, parts = True, []
    for wheel in range(1, len(effects.study.wheels)):
        run = effects.run("case1", wheel, PLAIN_LAW)
        detent = effects.detents[wheel - 1]
        if run["failed_at"] is not None:
            holds = False
            parts.append(f"{_wheel_label(effects, wheel)}: the run failed")
            continue
        limit = (detent["breakaway_measured"][0],) * 2 + (detent["breakaway_measured"][1],)
        below = all(run["tail_max_abs_tau_bar"][i] < limit[i] for i in range(3))
        stalled = _settling(run, 1e-4) is None
        holds &= below and stalled
        parts.append(f"{_wheel_label(effects, wheel)}: e to 1e-4 "
                     f"{format_seconds(_settling(run, 1e-4))}, tail commands (x, y, theta) "
                     + ", ".join(f"{v:.2g}" for v in run["tail_max_abs_tau_bar"])
                     + f" against a measured breakaway of {limit[1]:.2g} m/s^2 and "
                     f"{limit[2]:.2g} rad/s^2")
    return Finding("On explicit rollers the paper's law stalls in the detent in Case 1: e "
                   "never stays within 1e-4, and its commands over the tail stay below the "
                   "acceleration that breaks the robot away", holds, "; ".join(parts) + ".")


def observer_leaves_the_ideal_wheel_alone(rep: "Reproduction") -> Finding | None:
    effects = _real_wheels(rep, IMPLICIT_LAW, OBSERVER_LAW)
    if effects is None:
        return None
    worst, parts = 0.0, []
    for case in effects.study.cases:
        without, observed = (effects.run(case, 0, law) for law in (IMPLICIT_LAW,
                                                                   OBSERVER_LAW))
        for threshold in SETTLING_BANDS:
            a, b = _settling(without, threshold), _settling(observed, threshold)
            change = np.inf if a is None or b is None else abs(b - a) / a
            worst = max(worst, change)
            parts.append(f"{case} to {threshold:g}: {format_seconds(b)} against "
                         f"{format_seconds(a)}")
    return Finding("On the ideal (carrier) wheel the observer leaves the implicit law's "
                   f"settling times to {' and '.join(f'{t:g}' for t in SETTLING_BANDS)} "
                   f"within {SAME_SETTLING:.0%} (the prototype: within 1 to 4%)",
                   bool(worst <= SAME_SETTLING),
                   "With the observer against without: " + "; ".join(parts)
                   + f" (largest change {worst:.1%}).")


def observer_keeps_the_peak_torque(rep: "Reproduction") -> Finding | None:
    effects = _real_wheels(rep, IMPLICIT_LAW, OBSERVER_LAW)
    if effects is None:
        return None
    changes = []
    for case in effects.study.cases:
        for wheel in range(len(effects.study.wheels)):
            without, observed = (effects.run(case, wheel, law)
                                 for law in (IMPLICIT_LAW, OBSERVER_LAW))
            if without["failed_at"] is None and observed["failed_at"] is None:
                changes.append(observed["max_abs_wheel_torque"]
                               / without["max_abs_wheel_torque"] - 1.0)
    worst = max(np.abs(changes)) if changes else np.inf
    return Finding(f"The observer leaves the peak wheel torque within {SAME_PEAK_TORQUE:.0%} "
                   "on every wheel (the prototype: unchanged)", bool(worst <= SAME_PEAK_TORQUE),
                   f"Its change against the implicit law alone: {min(changes):+.1%} to "
                   f"{max(changes):+.1%} over {len(changes)} pairs of runs.")


def observer_effort_on_rollers(rep: "Reproduction") -> Finding | None:
    effects = _real_wheels(rep, PLAIN_LAW, OBSERVER_LAW)
    if effects is None or not effects.study.roller_counts:
        return None
    ratios, parts = [], []
    for case in effects.study.cases:
        for wheel in range(1, len(effects.study.wheels)):
            plain, observed = (effects.run(case, wheel, law) for law in (PLAIN_LAW,
                                                                       OBSERVER_LAW))
            if plain["failed_at"] is not None or observed["failed_at"] is not None:
                continue
            ratio = sum(observed["tv_tau_bar"]) / sum(plain["tv_tau_bar"])
            ratios.append(ratio)
            parts.append(f"{case}, {_wheel_label(effects, wheel)}: {ratio:.2f}x")
    if not ratios:
        return None
    return Finding(f"On roller wheels the observer costs at most {PROTOTYPE_TV_RISE:g} times "
                   "the paper's law's control effort (TV of tau_bar, summed; the prototype: "
                   "2 to 4 times)", bool(max(ratios) <= PROTOTYPE_TV_RISE),
                   "; ".join(parts) + ".")


def case2_keeps_a_floor_on_12_rollers(rep: "Reproduction") -> Finding | None:
    effects = _real_wheels(rep, *_present_laws(rep))
    if (effects is None or "case2" not in effects.study.cases
            or 12 not in effects.study.roller_counts):
        return None
    wheel = effects.study.roller_counts.index(12) + 1
    yaw = {law: effects.run("case2", wheel, law)["band_e"][2]
           for law in effects.study.laws
           if effects.run("case2", wheel, law)["failed_at"] is None}
    return Finding(f"Case 2 on 12 rollers keeps a yaw floor above {CASE2_YAW_FLOOR:g} rad "
                   "under every law (the prototype: about 3e-4 rad, the roller frequency "
                   "near the loop's Nyquist rate)",
                   bool(yaw) and min(yaw.values()) > CASE2_YAW_FLOOR,
                   "Max |e_theta| over the tail: " + "; ".join(
                       f"{' + '.join(law)}: {value:.1e} rad" for law, value in yaw.items())
                   + ".")


def _present_laws(rep: "Reproduction") -> tuple:
    effects = rep.studies.get("real_wheels")
    return () if effects is None else effects.study.laws


def more_rollers_drag_in_case2(rep: "Reproduction") -> Finding | None:
    effects = _real_wheels(rep, PLAIN_LAW)
    if effects is None or "case2" not in effects.study.cases or len(
            effects.study.roller_counts) < 2:
        return None
    counts = effects.study.roller_counts
    order = np.argsort(counts)
    bands = [band(effects.run("case2", int(k) + 1, PLAIN_LAW)) for k in order]
    evidence = "Max |e_i| over the tail: " + ", ".join(
        f"{counts[k]} rollers {b:.1e}" for k, b in zip(order, bands)) + "."
    if OBSERVER_LAW in effects.study.laws:
        estimates = [effects.run("case2", int(k) + 1, OBSERVER_LAW)["tail_mean_d_hat"]
                     for k in order]
        evidence += (" The observer's mean estimate of the yaw disturbance over the tail, "
                     "which the paper's law balances with a yaw error: " + ", ".join(
                         f"{counts[k]} rollers {d[2]:+.3f} rad/s^2"
                         for k, d in zip(order, estimates) if d is not None) + ".")
    return Finding("In Case 2, which keeps moving, the paper's law ends in a narrower band "
                   "on the wheel with more rollers (smaller ripple), as in Case 1",
                   _strictly_increasing(-np.array(bands)), evidence)


LATE_SETTLING = 0.10          # settling "shows the breakaway" when this much later ...
PROTOTYPE_LONGEST_TIME = 10.0  # ... than at the default T_f; the prototype's limit (in h)


def settling_delays(effects) -> np.ndarray:
    """By roller count and T_f of the real-wheel study's sweep: how much later Case 1's
    e settles to 1e-4 than at the default T_f (inf: never; NaN without the default)."""
    study = effects.study
    delays = np.full(effects.sweep.shape, np.nan)
    if DEFAULT_TIME_CONSTANT_SAMPLES not in study.time_constants:
        return delays
    default = study.time_constants.index(DEFAULT_TIME_CONSTANT_SAMPLES)
    for k in range(effects.sweep.shape[0]):
        reference = _settling(effects.sweep[k, default], 1e-4)
        for j in range(effects.sweep.shape[1]):
            t = _settling(effects.sweep[k, j], 1e-4)
            delays[k, j] = (np.inf if t is None or reference is None
                            else t / reference - 1.0)
    return delays


def longest_time_constant(effects) -> list[float | None]:
    """By roller count: the longest T_f [sampling periods] of the sweep up to which no
    T_f delays Case 1's settling to 1e-4 by more than :data:`LATE_SETTLING` (None: not
    even the shortest)."""
    times = np.array(effects.study.time_constants)
    order = np.argsort(times)
    longest = []
    for row in settling_delays(effects):
        late = row[order] > LATE_SETTLING
        count = int(np.argmax(late)) if late.any() else len(order)
        longest.append(float(times[order][count - 1]) if count else None)
    return longest


def detent_limits_the_time_constant(rep: "Reproduction") -> Finding | None:
    effects = _real_wheels(rep)
    if effects is None or effects.sweep.size == 0 or np.isnan(settling_delays(effects)).all():
        return None
    study = effects.study
    longest = longest_time_constant(effects)
    parts = [f"{n} rollers: " + ", ".join(
        f"{t:g} h {format_seconds(_settling(run, 1e-4))}"
        for t, run in zip(study.time_constants, effects.sweep[k]))
        + f" (longest within {LATE_SETTLING:.0%}: "
        + (f"{longest[k]:g} h)" if longest[k] is not None else "none)")
        for k, n in enumerate(study.roller_counts)]
    holds = all(value is not None and value >= PROTOTYPE_LONGEST_TIME for value in longest)
    holds &= bool(np.all(settling_delays(effects)[:, np.array(study.time_constants)
                                                  > PROTOTYPE_LONGEST_TIME] > LATE_SETTLING))
    return Finding(f"On explicit rollers the observer's T_f may reach "
                   f"{PROTOTYPE_LONGEST_TIME:g} h and no further: up to it Case 1 settles to "
                   f"1e-4 within {LATE_SETTLING:.0%} of the default "
                   f"{DEFAULT_TIME_CONSTANT_SAMPLES:g} h's, above it the breakaway shows "
                   "(the prototype's limit)", holds,
                   "Settling of e to 1e-4 by T_f: " + "; ".join(parts) + ".")


REAL_WHEELS = (observer_cancels_the_detent, paper_law_stalls_in_the_detent,
               observer_leaves_the_ideal_wheel_alone, observer_keeps_the_peak_torque,
               observer_effort_on_rollers, case2_keeps_a_floor_on_12_rollers,
               more_rollers_drag_in_case2, detent_limits_the_time_constant)


NOISE_FLOOR_RATIO = 1.5      # the observer "recovers the noise floor": band within 1.5x
ESTIMATE_NOISE_TOLERANCE = 0.15
ADDED_TV_TOLERANCE = 0.2     # the added-TV rule holds within 20% ...
ADDED_TV_FROM = 5.0          # ... for T_f of at least 5 sampling periods


def estimate_noise(gamma, sigma: float, period: float):
    """The standard deviation of each component of d_hat under white velocity noise of
    ``sigma`` per sample, for the filter gain gamma = h / T_f: the noise differenced over
    a step, sqrt(2) sigma / h, through the first-order filter,
    gamma sigma / h sqrt(2 / (2 - gamma))."""
    gamma = np.asarray(gamma, dtype=float)
    return gamma * sigma / period * np.sqrt(2.0 / (2.0 - gamma))


def added_tv(samples: int, sigma: float, time_constant):
    """The TV the observer adds to tau_bar over ``samples`` samples, for T_f >> h: each
    sample moves each of the 3 components of d_hat by gamma times the differenced noise,
    whose mean magnitude is sqrt(2 / pi) sqrt(2) sigma / h, so the sum is
    (6 / sqrt(pi)) samples sigma / T_f."""
    return 6.0 / np.sqrt(np.pi) * samples * sigma / np.asarray(time_constant, dtype=float)


def _noise(rep: "Reproduction"):
    return rep.studies.get("observer_noise")


def observer_recovers_the_noise_floor(rep: "Reproduction") -> Finding | None:
    trade = _noise(rep)
    if trade is None:
        return None
    observed, plain = trade.band_ratio[..., 2:], trade.band_ratio[..., 1]
    return Finding("Under velocity noise and a constant disturbance, the observer ends e "
                   f"within {NOISE_FLOOR_RATIO:g} times the band of the noise alone, at "
                   "every T_f", bool(np.all(observed <= NOISE_FLOOR_RATIO)),
                   f"Its band max ||e|| is {observed.min():.2f} to {observed.max():.2f} "
                   f"times the noise floor's, against {plain.min():.0f} to "
                   f"{plain.max():.0f} times without the observer.")


def estimate_noise_follows_the_filter(rep: "Reproduction") -> Finding | None:
    trade = _noise(rep)
    if trade is None:
        return None
    study = trade.study
    gamma = 1.0 / np.array(study.time_constants)
    predicted = np.array([estimate_noise(gamma, sigma, study.period)
                          for sigma in study.noise_levels])[:, None, :, None]
    error = trade.estimate_noise / predicted - 1.0
    return Finding("The estimate's noise is the velocity noise differenced over a step and "
                   "filtered: gamma sigma / h sqrt(2 / (2 - gamma)) per component, within "
                   f"{ESTIMATE_NOISE_TOLERANCE:.0%}",
                   bool(np.all(np.abs(error) <= ESTIMATE_NOISE_TOLERANCE)),
                   f"Measured over predicted: {1 + error.min():.2f} to {1 + error.max():.2f} "
                   f"over {error.size} components and runs.")


def observer_tv_follows_the_rule(rep: "Reproduction") -> Finding | None:
    trade = _noise(rep)
    if trade is None:
        return None
    study = trade.study
    times = np.array(study.time_constants)
    long = times >= ADDED_TV_FROM
    if not long.any():
        return None
    samples = int(round(CASES[study.case].duration / study.period))
    measured = (trade.tv_total[..., 2:] - trade.tv_total[..., :1])[..., long]
    predicted = np.array([added_tv(samples, sigma, times[long] * study.period)
                          for sigma in study.noise_levels])[:, None, :]
    ratio = measured / predicted
    return Finding("The TV the observer adds to the noise floor's is (6 / sqrt(pi)) N sigma "
                   f"/ T_f (N samples) within {ADDED_TV_TOLERANCE:.0%}, for T_f >= "
                   f"{ADDED_TV_FROM:g} h", bool(np.all(np.abs(ratio - 1.0) <= ADDED_TV_TOLERANCE)),
                   f"Measured over predicted: {ratio.min():.2f} to {ratio.max():.2f}.")


OBSERVER_NOISE = (observer_recovers_the_noise_floor, estimate_noise_follows_the_filter,
                  observer_tv_follows_the_rule)
