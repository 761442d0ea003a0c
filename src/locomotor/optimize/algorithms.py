"""The algorithms, driven by ask and tell so that the engine owns evaluation and storage.

``nsga2`` and ``ga`` are pymoo's (SBX crossover and polynomial mutation with the study's
probabilities), ``cmaes`` is cma's, searching the variables scaled to [0, 1]. Each is
seeded from the study's seed alone, so asking again with the same answers replays it:
a resumed study reads its stored answers and reaches the same state, bit for bit.

Every algorithm minimises. An individual that failed, went unstable, or misses an
objective's value is infeasible; so is one that breaks a constraint. pymoo ranks
infeasible individuals below every feasible one by their violation; CMA-ES adds
:data:`PENALTY` times the violation to the objective.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from locomotor.optimize.study import Study

PENALTY = 1e6
"""CMA-ES's penalty per unit of constraint violation."""

FAILED_OBJECTIVE = 1e30
"""The objective value the algorithms see for an individual with no value (it is also
infeasible, so it never ranks above one that was measured)."""


class Optimizer(Protocol):
    """An algorithm asked for a generation and told its objectives."""

    def ask(self) -> np.ndarray | None:
        """The next generation's variables ``(pop, n_var)``, or None when it has finished."""

    def tell(self, objectives: np.ndarray, violations: np.ndarray) -> None:
        """Tell a generation's objectives and constraint violations.

        Args:
            objectives: ``(pop, n_obj)``, minimised.
            violations: ``(pop, n_constraints)``; a value <= 0 is met.
        """

    def population(self) -> tuple[np.ndarray, np.ndarray]:
        """The current population's variables and objectives."""


def make_optimizer(study: Study, n_constraints: int) -> Optimizer:
    """The study's algorithm, seeded from its seed."""
    lows = np.array([v.bounds[0] for v in study.variables], dtype=float)
    highs = np.array([v.bounds[1] for v in study.variables], dtype=float)
    if study.algorithm.name == "cmaes":
        return CmaOptimizer(study, lows, highs)
    return PymooOptimizer(study, lows, highs, n_constraints)


class PymooOptimizer:
    """pymoo's NSGA-II or GA through its ask-and-tell interface."""

    def __init__(self, study: Study, lows: np.ndarray, highs: np.ndarray,
                 n_constraints: int) -> None:
        from pymoo.core.problem import Problem
        from pymoo.operators.crossover.sbx import SBX
        from pymoo.operators.mutation.pm import PM

        settings = study.algorithm
        self._problem = Problem(n_var=len(lows), n_obj=len(study.objectives),
                                n_ieq_constr=n_constraints, xl=lows, xu=highs)
        operators = {"pop_size": settings.pop_size,
                     "crossover": SBX(prob=settings.crossover_prob),
                     "mutation": PM(prob=settings.mutation_prob),
                     "eliminate_duplicates": True}
        if settings.name == "nsga2":
            from pymoo.algorithms.moo.nsga2 import NSGA2

            self._algorithm = NSGA2(**operators)
        else:
            from pymoo.algorithms.soo.nonconvex.ga import GA

            self._algorithm = GA(**operators)
        self._algorithm.setup(self._problem, termination=("n_gen", settings.generations),
                              seed=study.seed, verbose=False)
        self._asked = None

    def ask(self) -> np.ndarray | None:
        """The next generation's variables, or None after the last generation."""
        if not self._algorithm.has_next():
            return None
        self._asked = self._algorithm.ask()
        return np.asarray(self._asked.get("X"), dtype=float)

    def tell(self, objectives: np.ndarray, violations: np.ndarray) -> None:
        """Evaluate the asked population with the given values and advance."""
        from pymoo.core.evaluator import Evaluator
        from pymoo.problems.static import StaticProblem

        answers = {"F": objectives}
        if violations.shape[1]:
            answers["G"] = violations
        Evaluator().eval(StaticProblem(self._problem, **answers), self._asked)
        self._algorithm.tell(infills=self._asked)

    def population(self) -> tuple[np.ndarray, np.ndarray]:
        """The surviving population's variables and objectives."""
        pop = self._algorithm.pop
        return np.asarray(pop.get("X"), dtype=float), np.asarray(pop.get("F"), dtype=float)


class CmaOptimizer:
    """cma's CMA-ES on the variables scaled to [0, 1], one objective."""

    def __init__(self, study: Study, lows: np.ndarray, highs: np.ndarray) -> None:
        import cma

        settings = study.algorithm
        self._lows, self._span = lows, highs - lows
        # cma reads a seed of 0 as "draw one from the clock": derive a nonzero one.
        seed = int(np.random.SeedSequence(study.seed).generate_state(1)[0]) or 1
        options = {"popsize": settings.pop_size, "seed": seed, "bounds": [0.0, 1.0],
                   "verbose": -9, "verb_log": 0, "verb_disp": 0}
        self._es = cma.CMAEvolutionStrategy(np.full(len(lows), 0.5), settings.sigma0,
                                            options)
        self._left = settings.generations
        self._asked: list[np.ndarray] = []
        self._last: tuple[np.ndarray, np.ndarray] = (np.empty((0, len(lows))),
                                                     np.empty((0, 1)))

    def ask(self) -> np.ndarray | None:
        """The next generation's variables, or None after the last generation."""
        if self._left <= 0:
            return None
        self._asked = self._es.ask()
        return self._lows + self._span * np.asarray(self._asked, dtype=float)

    def tell(self, objectives: np.ndarray, violations: np.ndarray) -> None:
        """Tell the penalised objective and advance."""
        penalty = PENALTY * np.clip(violations, 0.0, None).sum(axis=1) if violations.size \
            else 0.0
        fitness = objectives[:, 0] + penalty
        self._es.tell(self._asked, fitness.tolist())
        self._last = (self._lows + self._span * np.asarray(self._asked), objectives)
        self._left -= 1

    def population(self) -> tuple[np.ndarray, np.ndarray]:
        """The last generation's variables and objectives."""
        return self._last
