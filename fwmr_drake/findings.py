"""The report's headline findings, each computed from the data as a checked predicate.

A finding is a small function of a :class:`~fwmr_drake.report.Reproduction` that returns
a :class:`Finding`: the claim (a sentence that does not depend on the outcome), whether
it holds, and the evidence (the numbers that decide it). A finding whose data the
reproduction lacks (a plant or a study that was not run) returns ``None``. The report
prints the findings as they come out, so its text cannot contradict its numbers.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable

import numpy as np

from fwmr_drake.cases import ASYMPTOTIC_ALPHA, CASES, FINITE_TIME_ALPHA
from fwmr_drake.control_law import ControlGains, lyapunov, settling_time_bound
from fwmr_drake.metrics import SETTLING_THRESHOLD
from fwmr_drake.tables import format_seconds

if TYPE_CHECKING:
    from fwmr_drake.report import Reproduction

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


def bound_grows_with_alpha(rep: "Reproduction") -> Finding | None:
    sweep = rep.studies.get("alpha")
    if sweep is None:
        return None
    order = np.argsort(sweep.alphas)
    finite = [(a, t) for a, t in zip(sweep.alphas[order], sweep.bound_T[order])
              if np.isfinite(t)]
    return Finding("The bound T grows with alpha (fig:alphaT)",
                   len(finite) > 1 and _strictly_increasing([t for _, t in finite]),
                   ", ".join(f"alpha {a:.3g}: {t:.2f} s" for a, t in finite) + ".")


def recommended_alphas_settle(rep: "Reproduction") -> Finding | None:
    sweep = rep.studies.get("alpha")
    if sweep is None:
        return None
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


def effort_rises_with_alpha(rep: "Reproduction") -> Finding | None:
    sweep = rep.studies.get("alpha")
    if sweep is None or len(sweep.alphas) < 2:
        return None
    order = np.argsort(sweep.alphas)
    tv = sweep.tv_total[order]
    lowest = sweep.alphas[order][int(np.nanargmin(tv))]
    return Finding("The control effort (TV) rises with alpha, smallest at the lowest alpha "
                   "(fig:alphaTV)", _strictly_increasing(tv),
                   f"TV is smallest at alpha = {lowest:.3g}; it is "
                   f"{tv[0]:.1f} at alpha = {sweep.alphas[order][0]:.3g} and "
                   f"{tv[-1]:.1f} at alpha = {sweep.alphas[order][-1]:.3g}.")


def upsilon_falls_with_alpha(rep: "Reproduction") -> Finding | None:
    sweep = rep.studies.get("alpha")
    if sweep is None or len(sweep.alphas) < 2:
        return None
    order = np.argsort(sweep.alphas)
    return Finding("The disturbance bound Upsilon falls as alpha rises (fig:robust2)",
                   _strictly_increasing(-sweep.upsilon[order]),
                   f"Upsilon(0.1, 0.1) from {sweep.upsilon[order][0]:.3f} at alpha = "
                   f"{sweep.alphas[order][0]:.3g} to {sweep.upsilon[order][-1]:.3f} at "
                   f"alpha = {sweep.alphas[order][-1]:.3g}.")


def bound_falls_with_gains(rep: "Reproduction") -> Finding | None:
    surface = rep.studies.get("gains")
    if surface is None:
        return None
    bound = surface.bound_T
    holds = bool(np.all(np.diff(bound, axis=0) <= 0.0) and np.all(np.diff(bound, axis=1) <= 0.0))
    return Finding("The bound T falls as either gain rises (fig:3dmesh)", holds,
                   f"T from {np.nanmax(bound):.2f} s to {np.nanmin(bound):.2f} s over "
                   f"lambda in [{min(surface.study.lambdas_eta):g}, "
                   f"{max(surface.study.lambdas_eta):g}].")


def effort_rises_with_gains(rep: "Reproduction") -> Finding | None:
    surface = rep.studies.get("gains")
    if surface is None or surface.tv_total.shape[0] != surface.tv_total.shape[1]:
        return None
    diagonal = np.diag(surface.tv_total)
    return Finding("The control effort (TV) rises with the gains along lambda_1 = lambda_2 "
                   "(the trade-off of fig:tradeoff)", _strictly_increasing(diagonal),
                   f"TV from {diagonal[0]:.1f} to {diagonal[-1]:.1f} along the diagonal; "
                   f"over the whole grid from {np.nanmin(surface.tv_total):.1f} to "
                   f"{np.nanmax(surface.tv_total):.1f}.")


def every_gain_settles(rep: "Reproduction") -> Finding | None:
    surface = rep.studies.get("gains")
    if surface is None:
        return None
    never = ~np.isfinite(surface.settling_eta)
    l1, l2 = np.meshgrid(surface.study.lambdas_eta, surface.study.lambdas_z, indexing="ij")
    evidence = f"{int(never.sum())} of {never.size} runs never settle"
    if never.any():
        evidence += (f"; the smallest min(lambda_1, lambda_2) among them is "
                     f"{np.min(np.minimum(l1, l2)[never]):g}")
    return Finding("Every gain of the surface settles e to 1e-6 under the sampled law, so "
                   "the measured time can follow T", not never.any(), evidence + ".")


def corollary_holds(rep: "Reproduction") -> Finding | None:
    rob = rep.studies.get("disturbance")
    if rob is None:
        return None
    parts = [f"alpha = {a:g}: {f:.0%} of {rob.study.samples} (worst final ||z2|| "
             f"{rob.final_norm_z2[i].max():.3f} = {rob.final_norm_z2[i].max() / rob.study.delta_z:.2f} D_z)"
             for i, (a, f) in enumerate(zip(rob.study.alphas, rob.fraction_inside))]
    return Finding("Constant disturbances within each alpha's own Upsilon end in N "
                   "(the corollary, eq. normbound)", bool(np.all(rob.inside)),
                   "Inside N at the end: " + "; ".join(parts) + ".")


def finite_time_is_more_robust(rep: "Reproduction") -> Finding | None:
    common = rep.studies.get("disturbance_common")
    if common is None:
        return None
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


def inertia_matters_more(rep: "Reproduction") -> Finding | None:
    mismatch = rep.studies.get("mismatch")
    if mismatch is None:
        return None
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
