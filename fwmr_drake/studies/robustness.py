"""Robustness: constant disturbances against the corollary's bound (eq. (29)), and a
controller whose model of the robot is off.

* :class:`DisturbanceStudy`: Monte Carlo over constant tau_bar_d with
  ||tau_bar_d|| <= Upsilon(D_eta, D_z), testing the corollary: the loop ends in the
  neighbourhood N (||e|| <= D_eta, ||z2|| <= D_z).
* :class:`MismatchStudy`: the controller's mass and yaw inertia off by up to 20%.
* :class:`RobustnessStudy`, the registered study: three disturbance studies (each alpha
  within its own Upsilon; every alpha within Upsilon at alpha = 1; the first with the
  disturbance observer) and the mismatch study.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import ClassVar, Iterator

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from fwmr_drake.core.bounds import disturbance_bound
from fwmr_drake.core.cases import ASYMPTOTIC_ALPHA, FINITE_TIME_ALPHA, case_config
from fwmr_drake.core.config import DEFAULT_PERIOD, FiniteTimeBackstepping, SimulationConfig
from fwmr_drake.core.control_law import DISCRETIZATIONS, ControlGains
from fwmr_drake.core.metrics import NEIGHBOURHOOD_SIZE
from fwmr_drake.core.model import MecanumDynamics
from fwmr_drake.core.observer import OBSERVERS
from fwmr_drake.core.validation import (require_alpha, require_choice, require_non_negative,
                                        require_positive, require_whole)
from fwmr_drake.studies.base import Finding, Study, StudyResult, case_label, present, register
from fwmr_drake.studies.runs import (MAX_SAMPLES, MAX_SEED, RunSummary, column, listed,
                                     part_summaries, part_tasks, require_alphas,
                                     require_grid)
from fwmr_drake.viz.tables import markdown_table


@dataclass(frozen=True)
class DisturbanceStudy(Study):
    """Constant body-frame disturbances tau_bar_d drawn uniformly in the ball
    ||tau_bar_d|| <= scale * Upsilon(D_eta, D_z), for each alpha (seeded). With
    ``bound_alpha`` set, every alpha faces the ball of Upsilon at that alpha instead
    (the same disturbances for all, to compare the controllers).

    A disturbance tau_bar_d = B tau_d enters the plant as the wheel torque
    tau_d = J^T M_q tau_bar_d. A run "ends inside N" when ||e|| <= D_eta and
    ||z2|| <= D_z over the whole tail of the run (its last ``STEADY_TAIL_FRACTION``).
    With ``observer="dob"`` the law cancels the disturbance observer's estimate
    (:mod:`fwmr_drake.core.observer`, default options).
    """

    alphas: tuple[float, ...] = (FINITE_TIME_ALPHA, ASYMPTOTIC_ALPHA)
    samples: int = 200
    delta_eta: float = NEIGHBOURHOOD_SIZE
    delta_z: float = NEIGHBOURHOOD_SIZE
    scale: float = 1.0
    seed: int = 0
    case: str = "case1"
    period: float = DEFAULT_PERIOD
    bound_alpha: float | None = None
    discretization: str = "explicit"
    observer: str = "none"

    name: ClassVar[str] = "disturbance"

    def __post_init__(self) -> None:
        object.__setattr__(self, "alphas", require_alphas(self.alphas))
        object.__setattr__(self, "samples", require_whole("samples", self.samples, 1,
                                                          MAX_SAMPLES))
        object.__setattr__(self, "seed", require_whole("seed", self.seed, 0, MAX_SEED))
        for name in ("delta_eta", "delta_z", "scale"):
            require_positive(name, getattr(self, name))
        require_non_negative("period", self.period)
        if self.bound_alpha is not None:
            require_alpha(self.bound_alpha)
        require_choice("discretization", self.discretization, DISCRETIZATIONS)
        require_choice("observer", self.observer, OBSERVERS)

    def upsilon(self, alpha: float) -> float:
        """The radius of the disturbance ball the controller with ``alpha`` faces."""
        return disturbance_bound(self.delta_eta, self.delta_z,
                                 ControlGains(self.bound_alpha or alpha))

    def disturbances(self) -> np.ndarray:
        """tau_bar_d, shape (len(alphas), samples, 3): the same unit directions and
        radii for every alpha, scaled by each alpha's Upsilon."""
        rng = np.random.default_rng(self.seed)
        directions = rng.normal(size=(self.samples, 3))
        directions /= np.linalg.norm(directions, axis=1, keepdims=True)
        radii = rng.uniform(size=(self.samples, 1)) ** (1.0 / 3.0)
        return np.stack([self.scale * self.upsilon(alpha) * radii * directions
                         for alpha in self.alphas])

    def configs(self) -> list[SimulationConfig]:
        base = case_config(self.case, period=self.period)
        to_wheels = MecanumDynamics(base.robot).wheel_torques
        return [case_config(self.case, alpha=alpha, period=self.period,
                            disturbance_torque=tuple(to_wheels(tau_bar_d)),
                            controller=FiniteTimeBackstepping(
                                discretization=self.discretization, observer=self.observer))
                for alpha, row in zip(self.alphas, self.disturbances()) for tau_bar_d in row]

    def assemble(self, summaries: list[RunSummary]) -> DisturbanceRobustness:
        shape = (len(self.alphas), self.samples)
        tail_e = column(s.tail_max_norm_e for s in summaries).reshape(shape)
        tail_z2 = column(s.tail_max_norm_z2 for s in summaries).reshape(shape)
        return DisturbanceRobustness(
            study=self, tau_bar_d=self.disturbances(),
            upsilon=np.array([self.upsilon(a) for a in self.alphas]),
            inside=(tail_e <= self.delta_eta) & (tail_z2 <= self.delta_z),
            final_norm_e=column(s.final_norm_e for s in summaries).reshape(shape),
            final_norm_z2=column(s.final_norm_z2 for s in summaries).reshape(shape),
            tail_max_norm_e=tail_e, tail_max_norm_z2=tail_z2)


@dataclass
class DisturbanceRobustness:
    """Arrays of shape (len(alphas), samples) (``tau_bar_d``: (..., 3))."""

    study: DisturbanceStudy
    tau_bar_d: np.ndarray
    upsilon: np.ndarray
    inside: np.ndarray
    final_norm_e: np.ndarray
    final_norm_z2: np.ndarray
    tail_max_norm_e: np.ndarray
    tail_max_norm_z2: np.ndarray

    @property
    def fraction_inside(self) -> np.ndarray:
        return self.inside.mean(axis=1)

    def record(self) -> dict:
        study = self.study
        return {
            "case": study.case, "alphas": list(study.alphas), "samples": study.samples,
            "seed": study.seed, "delta_eta": study.delta_eta, "delta_z": study.delta_z,
            "scale": study.scale, "bound_alpha": study.bound_alpha,
            "observer": study.observer, "upsilon": self.upsilon,
            "fraction_inside": self.fraction_inside,
            "worst_final_norm_e": self.final_norm_e.max(axis=1),
            "worst_final_norm_z2": self.final_norm_z2.max(axis=1),
            "worst_tail_norm_e": self.tail_max_norm_e.max(axis=1),
            "worst_tail_norm_z2": self.tail_max_norm_z2.max(axis=1)}


@dataclass(frozen=True)
class MismatchStudy(Study):
    """The controller's model with the mass and the yaw inertia scaled by factors (the
    plant keeps the true values), on Case 2."""

    mass_factors: tuple[float, ...] = (0.8, 0.9, 1.0, 1.1, 1.2)
    inertia_factors: tuple[float, ...] = (0.8, 1.0, 1.2)
    alphas: tuple[float, ...] = (FINITE_TIME_ALPHA, ASYMPTOTIC_ALPHA)
    case: str = "case2"
    period: float = DEFAULT_PERIOD
    discretization: str = "explicit"

    name: ClassVar[str] = "mismatch"

    def __post_init__(self) -> None:
        object.__setattr__(self, "mass_factors",
                           require_grid("mass_factors", self.mass_factors))
        object.__setattr__(self, "inertia_factors",
                           require_grid("inertia_factors", self.inertia_factors))
        object.__setattr__(self, "alphas", require_alphas(self.alphas))
        require_non_negative("period", self.period)
        require_choice("discretization", self.discretization, DISCRETIZATIONS)

    def configs(self) -> list[SimulationConfig]:
        robot = case_config(self.case).robot
        return [case_config(self.case, alpha=alpha, period=self.period,
                            controller_robot=replace(robot, mass=robot.mass * fm,
                                                     yaw_inertia=robot.yaw_inertia * fi),
                            controller=FiniteTimeBackstepping(
                                discretization=self.discretization))
                for alpha in self.alphas for fm in self.mass_factors
                for fi in self.inertia_factors]

    def assemble(self, summaries: list[RunSummary]) -> ParametricMismatch:
        shape = (len(self.alphas), len(self.mass_factors), len(self.inertia_factors))
        return ParametricMismatch(
            study=self,
            tail_max_norm_e=column(s.tail_max_norm_e for s in summaries).reshape(shape),
            tail_rms_norm_e=column(s.tail_rms_norm_e for s in summaries).reshape(shape),
            settling_eta_1e2=column(s.settling_eta_bands[2] for s in summaries
                                    ).reshape(shape))


@dataclass
class ParametricMismatch:
    """Arrays of shape (len(alphas), len(mass_factors), len(inertia_factors)): the
    tracking error over the tail of the run, and the settling of e into 1e-2."""

    study: MismatchStudy
    tail_max_norm_e: np.ndarray
    tail_rms_norm_e: np.ndarray
    settling_eta_1e2: np.ndarray

    def matched(self) -> tuple[int, int]:
        """The indices of the matched model (factors 1, 1), if on the grid."""
        return (self.study.mass_factors.index(1.0), self.study.inertia_factors.index(1.0))

    def record(self) -> dict:
        study = self.study
        return {"case": study.case, "alphas": list(study.alphas),
                "mass_factors": list(study.mass_factors),
                "inertia_factors": list(study.inertia_factors),
                "tail_max_norm_e": self.tail_max_norm_e,
                "tail_rms_norm_e": self.tail_rms_norm_e,
                "settling_eta_1e2": self.settling_eta_1e2}


@register("robustness", help="disturbance Monte Carlo and parametric mismatch", order=40,
          title="Robustness")
@dataclass(frozen=True)
class RobustnessStudy(Study):
    """Constant disturbances within Upsilon (eq. (29)) at each alpha of ``alphas``,
    ``samples`` of them per alpha (seeded): each alpha within its own Upsilon, with and
    without the disturbance observer, and every alpha within Upsilon at alpha = 1; and
    the controller's mass and yaw inertia scaled by the factors, at the same alphas."""

    alphas: tuple[float, ...] = DisturbanceStudy.alphas
    samples: int = DisturbanceStudy.samples
    seed: int = DisturbanceStudy.seed
    mass_factors: tuple[float, ...] = MismatchStudy.mass_factors
    inertia_factors: tuple[float, ...] = MismatchStudy.inertia_factors

    def __post_init__(self) -> None:
        parts = self.parts()   # they check the options
        object.__setattr__(self, "alphas", parts["disturbance"].alphas)

    def parts(self) -> dict[str, DisturbanceStudy | MismatchStudy]:
        """The studies it is made of, by the name of their record."""
        common = {"alphas": self.alphas, "samples": self.samples, "seed": self.seed}
        return {"disturbance": DisturbanceStudy(**common),
                "disturbance_common": DisturbanceStudy(**common, bound_alpha=1.0),
                "disturbance_observer": DisturbanceStudy(**common, observer="dob"),
                "mismatch": MismatchStudy(self.mass_factors, self.inertia_factors,
                                          alphas=self.alphas)}

    def tasks(self) -> list:
        return part_tasks([part.configs() for part in self.parts().values()])

    def assemble(self, results: list) -> Robustness:
        parts = self.parts()
        disturbance, common, observed, mismatch = (
            part.assemble(summaries) for part, summaries in zip(
                parts.values(), part_summaries([p.configs() for p in parts.values()],
                                               results)))
        return Robustness(self, disturbance, common, observed, mismatch)

    @classmethod
    def add_arguments(cls, parser) -> None:
        parser.add_argument("--alphas", type=float, nargs="*", default=cls.alphas,
                            help=f"values of alpha (default {listed(cls.alphas)})")
        parser.add_argument("--samples", type=int, default=cls.samples,
                            help="disturbances per alpha (default %(default)s)")
        parser.add_argument("--seed", type=int, default=cls.seed,
                            help="seed of the disturbance draw (default %(default)s)")

    @classmethod
    def from_arguments(cls, args) -> RobustnessStudy:
        return cls(tuple(args.alphas), args.samples, args.seed)


@dataclass
class Robustness(StudyResult):
    """The disturbance studies (each alpha within its own Upsilon; all within Upsilon
    at alpha = 1; the first with the observer) and the mismatch study."""

    study: RobustnessStudy
    disturbance: DisturbanceRobustness
    common: DisturbanceRobustness
    observed: DisturbanceRobustness
    mismatch: ParametricMismatch

    def findings(self) -> list[Finding]:
        return present(corollary_holds(self.disturbance),
                       finite_time_is_more_robust(self.common),
                       inertia_matters_more(self.mismatch))

    def figures(self) -> Iterator[tuple[str, Figure]]:
        yield "disturbance", disturbance_figure(self.disturbance)
        yield "disturbance_common", disturbance_figure(self.common)
        yield "disturbance_observer", disturbance_figure(self.observed)
        yield "mismatch", mismatch_figure(self.mismatch)

    def section(self, figure_paths: dict[str, str]) -> list[str]:
        lines = [f"## {self.study.title}", ""]
        for stem, rob, label, observed in (
                ("disturbance", self.disturbance, "each alpha within its own Upsilon",
                 self.observed),
                ("disturbance_common", self.common, "both within Upsilon at alpha = 1",
                 None)):
            study = rob.study
            lines += [f"Constant tau_bar_d, {study.samples} per alpha, uniform in the ball "
                      f"({label}), seed {study.seed}, {case_label(study.case)}, N: "
                      f"||e|| <= {study.delta_eta:g}, ||z2|| <= {study.delta_z:g}:", ""]
            # the observer's columns: the same disturbances, with the observer
            lines += markdown_table(
                ["alpha", "Upsilon", "end inside N",
                 *(["end inside N with the observer"] if observed else []),
                 "worst final ||e||", "worst final ||z2||",
                 *(["worst final ||e||, observer"] if observed else [])],
                [[f"{a:g}", f"{rob.upsilon[i]:.3f}", f"{rob.fraction_inside[i]:.1%}",
                  *([f"{observed.fraction_inside[i]:.1%}"] if observed else []),
                  f"{rob.final_norm_e[i].max():.4f}", f"{rob.final_norm_z2[i].max():.4f}",
                  *([f"{observed.final_norm_e[i].max():.1e}"] if observed else [])]
                 for i, a in enumerate(study.alphas)])
            lines += ["", *_image(figure_paths, stem), ""]
        mismatch = self.mismatch
        study = mismatch.study
        lines += [f"Parametric mismatch, {study.case}: the controller's mass and yaw inertia "
                  "scaled, the plant true. Max ||e|| over the last 10% of the run:", ""]
        rows = [[f"{alpha:g}", f"{fm:g}"] + [f"{mismatch.tail_max_norm_e[a, m, i]:.2e}"
                                            for i in range(len(study.inertia_factors))]
                for a, alpha in enumerate(study.alphas)
                for m, fm in enumerate(study.mass_factors)]
        lines += markdown_table(["alpha", "mass factor"]
                                + [f"inertia x{f:g}" for f in study.inertia_factors], rows)
        return lines + ["", *_image(figure_paths, "mismatch"), ""]

    def record(self) -> dict:
        return {"disturbance": self.disturbance.record(),
                "disturbance_common": self.common.record(),
                "disturbance_observer": self.observed.record(),
                "mismatch": self.mismatch.record()}


def _image(figure_paths: dict[str, str], stem: str) -> list[str]:
    return [f"![{stem}]({figure_paths[stem]})"] if stem in figure_paths else []


# --------------------------------------------------------------------------- findings


def _index(values, value):
    """The position of ``value`` in ``values``, or None."""
    values = list(np.asarray(values, dtype=float))
    return values.index(value) if value in values else None


def corollary_holds(rob: DisturbanceRobustness) -> Finding:
    parts = [f"alpha = {a:g}: {f:.0%} of {rob.study.samples} (worst final ||z2|| "
             f"{rob.final_norm_z2[i].max():.3f} = "
             f"{rob.final_norm_z2[i].max() / rob.study.delta_z:.2f} D_z)"
             for i, (a, f) in enumerate(zip(rob.study.alphas, rob.fraction_inside))]
    return Finding("Constant disturbances within each alpha's own Upsilon end in N "
                   "(the corollary, eq. (29))", bool(np.all(rob.inside)),
                   "Inside N at the end: " + "; ".join(parts) + ".", headline=True)


def finite_time_is_more_robust(common: DisturbanceRobustness) -> Finding | None:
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
                   f"||e|| {worst[ft]:.3f} against {worst[asym]:.3f}.", headline=True)


def inertia_matters_more(mismatch: ParametricMismatch) -> Finding | None:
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
                   "; ".join(parts) + ".", headline=True)


# --------------------------------------------------------------------------- figures


def disturbance_figure(robustness: DisturbanceRobustness) -> Figure:
    """Final ||e|| against ||z2|| of every Monte Carlo run, beside the neighbourhood N."""
    study = robustness.study
    figure = Figure(figsize=(6 * len(study.alphas), 4.8), layout="constrained")
    panels = np.atleast_1d(figure.subplots(1, len(study.alphas)))
    for axes, i, alpha in zip(panels, range(len(study.alphas)), study.alphas):
        tau = robustness.tau_bar_d[i]
        yaw_share = np.abs(tau[:, 2]) / np.maximum(np.linalg.norm(tau, axis=1), 1e-300)
        points = axes.scatter(robustness.final_norm_e[i], robustness.final_norm_z2[i],
                              c=yaw_share, cmap="coolwarm", vmin=0, vmax=1, s=14)
        axes.add_patch(Rectangle((0, 0), study.delta_eta, study.delta_z, fill=False,
                                 edgecolor="k", linestyle="--", label="N"))
        axes.set_xlabel("final ||e||")
        axes.set_ylabel("final ||z2||")
        axes.set_title(f"alpha = {alpha:g}: {100 * robustness.fraction_inside[i]:.0f}% "
                       f"end inside N (||tau_bar_d|| <= {robustness.upsilon[i]:.3f})")
        axes.grid(True, alpha=0.3)
    figure.colorbar(points, ax=panels[-1], label="|yaw component| / ||tau_bar_d||")
    return figure


def mismatch_figure(mismatch: ParametricMismatch) -> Figure:
    """Tracking error over the run's tail against the controller's mass factor."""
    study = mismatch.study
    figure = Figure(figsize=(7, 4.5), layout="constrained")
    axes = figure.subplots()
    for a, alpha in enumerate(study.alphas):
        for j, factor in enumerate(study.inertia_factors):
            axes.semilogy(study.mass_factors, mismatch.tail_max_norm_e[a, :, j],
                          "o-" if a == 0 else "s--", color=f"C{j}",
                          label=f"alpha {alpha:g}, inertia x{factor:g}")
    axes.set_xlabel("controller mass / true mass")
    axes.set_ylabel("max ||e|| over the last 10% of the run")
    axes.legend(fontsize="small")
    axes.grid(True, which="both", alpha=0.3)
    axes.set_title(f"Parametric mismatch, {study.case}")
    return figure
