"""CMA-ES path optimisation over continuous waypoints, executed one step at a time.

Each replanning step optimises a sequence of ``horizon`` waypoints ``(x, y)`` in metres with
CMA-ES and executes the first move of the best plan found:

* **Engine** (``engine``): ``vectorised`` (default), the tutorial CMA-ES of
  :mod:`ippbench.planners.cma_engine` on whole arrays; ``pycma``, the ``cma`` package (the
  engine of versions 1-2, kept as the variant ``planner=cmaes_pycma``). Both minimise the
  negated objective from the same start with the same population, iterations and step size;
  they differ in cma's step-size control and in cost (``docs/scaling.md``).

* **Search space**: CMA-ES samples genotypes; cma's box-constraint transformation
  (:func:`box_transform`, whole populations at once) maps them to continuous waypoints
  inside the terrain, for either engine.
* **Decoding** (:meth:`CMAESPlanner.decode`): every sample is turned into the lattice path
  the UAV can fly: each waypoint in turn becomes the valid move (on the lattice, within the
  budget left after the moves before it) from the previous decoded point whose destination
  lies nearest to it (ties: the cheaper move). The objective scores that path, so the plan
  scored is the plan flown. Scoring the raw waypoints instead (version 1) rewarded plans no
  action can fly: a hop of millimetres costs a fraction of a second of flight time, so its
  reward *per second* was unbounded, and a 40 m segment collects a whole lane of images for
  one acceleration, while an action moves at most ``move_radius_steps`` lattice steps. The
  first waypoint was then snapped to a move that had never been scored, which put version 1
  5–7 II points below greedy on the calibration missions.
* **Initialisation**: the sequential greedy path over lattice actions (one-step look-ahead,
  chained); it decodes to itself, so CMA-ES starts from greedy and can only keep or improve
  on it in its objective.
* **Objective** (maximised): the formulation reward accumulated along the decoded path with
  the belief look-ahead (expected observations for discrete maps, so the objective is
  deterministic), divided by the path's total flight time (trapezoidal profile per move).
  A whole generation is scored at once (:meth:`CMAESPlanner.path_values`: one batched
  sensor call and one batched look-ahead, ``simulate_paths``); :meth:`CMAESPlanner.path_value`
  is the same objective for one path, segment by segment, and the reference the tests hold
  the batch to.
* **Execution**: the first move of the best decoded path.
* **Randomness**: CMA-ES samples from the planner's stream (cma: its ``randn`` option, and
  it is told not to seed ``numpy.random``); the global RNG state is saved and restored
  around it as a guard, so the planner never touches global state. Nor does it read cma's
  signals file (options from a ``cma_signals.in`` in the working directory).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np

from ippbench.errors import IppbenchError, check_integer, check_positive
from ippbench.mission import BUDGET_TOLERANCE_S, PlanningContext
from ippbench.planner import Planner, break_ties, one_step_scores
from ippbench.planners.cma_engine import VectorisedCMAES
from ippbench.sensors import PathSites

#: The CMA-ES engines ``planner.params.engine`` names (see :class:`CMAESPlanner.Params`).
ENGINES = ("vectorised", "pycma")
#: Termination tolerances of either engine: the search's values (reward per second) and its
#: genotype (metres).
CMA_TOLFUN, CMA_TOLX = 1e-12, 1e-6


class CMAESPlanner(Planner):
    """CMA-ES over ``horizon`` continuous waypoints (see the module docstring)."""

    name = "cmaes"
    version = 3  # v3: the vectorised CMA-ES engine; v2: samples decoded to flyable paths
    stochastic = True

    @dataclass
    class Params:
        """CMA-ES hyperparameters (reference: population 12, 32 iterations) and engine."""

        horizon: int = 4  # waypoints optimised per step (cost grows ~ horizon²)
        popsize: int = 12
        max_iter: int = 32
        sigma0_m: float = 5.0  # initial step size in metres (one lattice spacing)
        # vectorised: planners/cma_engine.py (Hansen's tutorial CMA-ES on whole arrays);
        # pycma: the cma package (the engine before v3; the same algorithm family, its own
        # step-size control, about 4x the cost a generation)
        engine: str = "vectorised"

    def validate_params(self) -> None:
        p = self.params
        for key, lowest in (("horizon", 1), ("popsize", 2), ("max_iter", 1)):
            check_integer(f"planner.params.{key}", getattr(p, key), lowest)
        check_positive("planner.params.sigma0_m", p.sigma0_m)
        if p.engine not in ENGINES:
            raise IppbenchError(f"planner.params.engine must be one of {list(ENGINES)}, "
                                f"got {p.engine!r}")

    def reset(self, spec, formulation, rng: np.random.Generator) -> None:
        super().reset(spec, formulation, rng)
        self._lattice = LatticeTables.of(spec)  # what decode looks up, per mission

    # --- path evaluation -------------------------------------------------------------------
    def path_value(self, ctx: PlanningContext, waypoints_m: np.ndarray) -> float:
        """Reward per second of flight along ``waypoints_m`` (shape ``(H, 2)``), truncated to
        the remaining budget."""
        view, prev, carry = ctx.belief, ctx.position_m, ctx.carry_m
        total_r, total_t, budget = 0.0, 0.0, ctx.budget_left_s
        for wp in waypoints_m:
            d = float(np.hypot(*(wp - prev)))
            t = float(self.spec.kinematics.flight_time(d))
            if t <= 1e-9:
                continue
            if not self.spec.fits_budget(total_t + t, budget):
                break
            nxt = view.simulate(ctx.sensor.sites(prev, wp, carry))
            total_r += self.formulation.reward(view, nxt)
            total_t += t
            view, prev, carry = nxt, wp, float(ctx.sensor.carry_after(d, carry))
        return total_r / total_t if total_t > 0 else 0.0

    def path_values(self, ctx: PlanningContext, paths_m: np.ndarray) -> np.ndarray:
        """:meth:`path_value` of ``B`` paths at once, shape ``(B,)``.

        Args:
            ctx: The planning context.
            paths_m: Waypoints in metres, shape ``(B, H, 2)``.
        """
        paths_m = np.asarray(paths_m, float)
        B, H = paths_m.shape[:2]
        starts = np.concatenate([np.broadcast_to(ctx.position_m, (B, 1, 2)), paths_m[:, :-1]],
                                axis=1)
        d = np.hypot(*np.moveaxis(paths_m - starts, -1, 0))
        t = np.asarray(self.spec.kinematics.flight_time(d), float).reshape(B, H)
        moving = t > 1e-9
        # truncation: a segment counts while the counted time so far fits the budget
        counted = moving & self.spec.fits_budget(np.cumsum(np.where(moving, t, 0.0), axis=1),
                                                 ctx.budget_left_s)
        path, step = np.nonzero(counted)
        total_t = np.where(counted, t, 0.0).sum(axis=1)
        if len(path) == 0:
            return np.zeros(B)
        # the sensor's carry at the start of every segment, flown in order along its path
        carry = np.empty((B, H))
        c = np.full(B, float(ctx.carry_m))
        for k in range(H):
            carry[:, k] = c
            c = np.where(counted[:, k], ctx.sensor.carry_after(d[:, k], c), c)
        sites, seg = ctx.sensor.segments_sites(starts[path, step], paths_m[path, step],
                                               carry[path, step])
        states = ctx.belief.simulate_paths(PathSites(sites, path[seg], step[seg], B, H))
        r = self.formulation.pair_rewards(states.step(slice(None, -1)),
                                          states.step(slice(1, None))).sum(axis=1)
        return np.where(total_t > 0, r / np.where(total_t > 0, total_t, 1.0), 0.0)

    def scored_values(self, ctx: PlanningContext, paths_m: np.ndarray,
                      cache: dict[bytes, float]) -> np.ndarray:
        """:meth:`path_values` of ``B`` decoded paths (shape ``(B, H, 2)``), each distinct
        path scored once per ``cache``.

        The objective of a decoded path is a function of its waypoints and the context
        alone, and the population concentrates as the search converges: in a replanning step
        most decoded samples repeat a path an earlier generation (or a sibling) already
        scored, so ``cache`` (one per ``plan()``, keyed by the waypoints' bytes) makes the
        look-ahead run only for new paths (about a third of the samples on the default
        continuous mission).
        """
        keys = [row.tobytes() for row in np.ascontiguousarray(paths_m, float)]
        new = list(dict.fromkeys(k for k in keys if k not in cache))
        if new:
            first = {k: i for i, k in reversed(list(enumerate(keys)))}
            values = self.path_values(ctx, paths_m[[first[k] for k in new]])
            cache.update(zip(new, values.tolist(), strict=True))
        return np.array([cache[k] for k in keys])

    def decode(self, ctx: PlanningContext, paths_m: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray]:
        """The flyable lattice paths nearest to ``B`` waypoint sequences.

        Waypoint ``k`` of a path becomes the valid move from the path's decoded point
        ``k - 1`` (the pose for ``k = 0``) whose destination is nearest to it, ties to the
        cheaper move; valid means on the lattice and within the budget left after the
        decoded moves before it. A path with no valid move left stays where it is, which
        :meth:`path_values` counts as no flight.

        Args:
            ctx: The planning context.
            paths_m: Waypoints in metres, shape ``(B, H, 2)``.

        Returns:
            The decoded waypoints in metres, shape ``(B, H, 2)``, and each path's first
            move (action index), shape ``(B,)``, ``-1`` where none is valid.
        """
        paths_m = np.asarray(paths_m, float)
        B, H = paths_m.shape[:2]
        lat = self._lattice
        costs, rows = self.spec.action_costs_s, np.arange(B)
        point = np.full(B, lat.index(ctx.position))  # flat lattice index of each path's point
        budget = np.full(B, float(ctx.budget_left_s))
        out, first = np.empty((B, H, 2)), np.full(B, -1, np.int64)
        for k in range(H):  # H is a handful; each step is one (B, A) array operation
            # spec.valid_mask's test, its lattice half looked up
            ok = lat.on[point] & (costs <= budget[:, None] + BUDGET_TOLERANCE_S)
            gap = lat.dest_m[point] - paths_m[:, k, None, :]
            # distances in metres dominate; the cost (seconds) only breaks exact ties
            key = np.where(ok, np.hypot(gap[..., 0], gap[..., 1]) * 1e3 + costs[None], np.inf)
            a = np.argmin(key, axis=1)
            moved = ok[rows, a]
            point = np.where(moved, lat.dest[point, a], point)
            budget = budget - np.where(moved, costs[a], 0.0)
            if k == 0:
                first = np.where(moved, a, -1)
            out[:, k] = lat.point_m[point]
        return out, first

    def greedy_path(self, ctx: PlanningContext) -> np.ndarray:
        """Sequential greedy lattice path of up to ``horizon`` waypoints, shape ``(H, 2)``."""
        spec, view = self.spec, ctx.belief
        pos, budget, pts = np.asarray(ctx.position), ctx.budget_left_s, []
        carry = ctx.carry_m
        for _ in range(int(self.params.horizon)):
            valid = np.flatnonzero(spec.valid_mask(pos, budget))
            if len(valid) == 0:
                break
            scores = one_step_scores(ctx, self.formulation, valid, True, view, pos, carry)
            a = int(valid[break_ties(ctx, self.formulation, valid, scores, view, pos, carry)])
            view = view.simulate(ctx.sites(a, pos, carry))
            carry = float(ctx.carry_after(a, carry))
            budget -= float(spec.action_costs_s[a])
            pos = spec.destination(pos, a)
            pts.append(spec.lattice.position_m(pos))
        while len(pts) < int(self.params.horizon):  # pad so the search space has fixed size
            pts.append(pts[-1] if pts else ctx.position_m)
        return np.array(pts, float)

    def plan(self, ctx: PlanningContext) -> int:
        import cma

        init = self.greedy_path(ctx)
        decoded, first = self.decode(ctx, init[None])
        best_x, best_a = decoded[0], int(first[0])
        cache: dict[bytes, float] = {}
        best_v = float(self.scored_values(ctx, decoded, cache)[0])
        side = self.spec.grid.side_m
        # cma's box bounds are its coordinate-wise transformation from the sampled genotype
        # to the phenotype; cma applies it to one solution at a time in Python, which cost
        # about a tenth of plan(). cma runs on genotypes here and the same transformation
        # maps the whole population at once (same samples, same phenotypes, same actions).
        bounds = cma.transformations.BoxConstraintsLinQuadTransformation([[0.0, side]])
        x0 = bounds.inverse(init.ravel())
        saved = np.random.get_state()  # noqa: NPY002 - guard: cma must not leave a trace
        try:
            es = new_search(x0, self.params, self.rng)
            while not es.stop():
                xs = es.ask()
                phenotypes = box_transform(np.asarray(xs), 0.0, side)
                decoded, first = self.decode(ctx, phenotypes.reshape(len(xs), -1, 2))
                values = self.scored_values(ctx, decoded, cache)
                tell(es, xs, -values)
                i = int(np.argmax(values))
                if values[i] > best_v and first[i] >= 0:
                    best_v, best_x, best_a = float(values[i]), decoded[i], int(first[i])
        finally:
            np.random.set_state(saved)  # noqa: NPY002
        self.last_path_m, self.last_value = best_x, best_v  # for inspection and tests
        return best_a


@dataclass(frozen=True)
class LatticeTables:
    """What :meth:`CMAESPlanner.decode` needs of every lattice point, computed once per
    mission (the same functions on the same numbers, so the same values bit for bit).

    With ``L`` lattice points (flat index ``row * n + col``) and ``A`` moves:
    ``point_m`` ``(L, 2)`` the points' positions in metres; ``dest`` ``(L, A)`` the flat
    index of each move's destination (``-1`` off the lattice); ``on`` ``(L, A)`` whether it is
    on the lattice; ``dest_m`` ``(L, A, 2)`` the destinations' positions in metres.
    """

    n: int
    point_m: np.ndarray
    dest: np.ndarray
    on: np.ndarray
    dest_m: np.ndarray

    @classmethod
    def of(cls, spec) -> LatticeTables:
        lattice, n = spec.lattice, spec.lattice.n
        ij = np.stack(np.meshgrid(np.arange(n), np.arange(n), indexing="ij"), -1).reshape(-1, 2)
        dest_ij = ij[:, None, :] + spec.actions.moves[None]
        on = lattice.contains(dest_ij)
        dest = np.where(on, dest_ij[..., 0] * n + dest_ij[..., 1], -1)
        return cls(n, lattice.position_m(ij), dest, on, lattice.position_m(dest_ij))

    def index(self, ij) -> int:
        """Flat index of lattice point ``(row, col)``."""
        return int(ij[0]) * self.n + int(ij[1])


def new_search(x0: np.ndarray, params: CMAESPlanner.Params, rng: np.random.Generator):
    """The CMA-ES run of one ``plan()`` on ``params.engine`` from genotype ``x0`` (shape
    ``(2·horizon,)``): ``ask`` / ``tell`` / ``stop``, minimising, sampling from ``rng``."""
    if params.engine == "pycma":
        return new_strategy(x0, float(params.sigma0_m), cma_options(params, rng))
    return VectorisedCMAES(x0, float(params.sigma0_m), int(params.popsize),
                           int(params.max_iter), lambda lam, n: rng.standard_normal((lam, n)),
                           tolfun=CMA_TOLFUN, tolx=CMA_TOLX)


def tell(es, solutions, values: np.ndarray) -> None:
    """Tell a run of :func:`new_search` the values (to minimise, shape ``(λ,)``) of the
    population it last asked, in the form its engine takes: cma gets a list and
    ``check_points=False``, since every solution comes from its ``ask()`` and it keeps no
    archive to tell them apart (:func:`new_strategy`)."""
    if isinstance(es, VectorisedCMAES):
        es.tell(solutions, values)
    else:
        es.tell(solutions, np.asarray(values).tolist(), check_points=False)


def cma_options(params: CMAESPlanner.Params, rng: np.random.Generator) -> dict:
    """The options :meth:`CMAESPlanner.plan` gives cma: population and iterations from
    ``params``, samples from ``rng``, no seeding of ``numpy.random``, no output.

    ``signals_filename``: by default cma reads options from a ``cma_signals.in`` in the
    working directory at every ``stop()``, so a stray file there would change the search.
    """
    return {"popsize": int(params.popsize), "maxiter": int(params.max_iter),
            "seed": np.nan, "verbose": -9, "verb_log": 0,
            "verb_disp": 0, "tolfun": CMA_TOLFUN, "tolx": CMA_TOLX, "signals_filename": "",
            "randn": lambda lam, n: rng.standard_normal((lam, n))}


#: cma's options as its constructor evaluated them, per (dimension, fixed options); the
#: per-plan ``randn`` and ``seed`` are set again every time (see :func:`new_strategy`).
_EVALUATED_OPTIONS: dict[tuple, dict] = {}


def new_strategy(x0: np.ndarray, sigma0: float, opts: dict):
    """``cma.CMAEvolutionStrategy(x0, sigma0, opts)``, its options evaluated once per process.

    cma's constructor evaluates every one of its ~100 option defaults from a string (e.g.
    ``'4 + 3 * np.log(N)'``) at every construction: 1.7 ms of the 4.3 ms it takes, once per
    ``plan()``. The evaluated values depend only on the dimension ``N`` and on the options
    given, so the first construction's evaluated options (``es.opts``) are kept and later
    constructions are given them in place of the strings: cma then evaluates nothing and
    builds the same strategy (tested: equal options, the same samples and updates). A deep
    copy each time, so no state of one search can leak into the next.

    The strategy keeps no archive of the solutions it sent (``sent_solutions``: cma's
    ``get_CMASolutionDict(False)``, its documented switch ``archive_sent_solutions`` for one
    strategy). cma keys that archive by hashing every sample in ``ask`` and looks each one up
    again in ``tell``, for two things: the genotype of a sample whose phenotype a
    ``bounds`` transformation changed, and telling ``ask``'s samples apart from solutions
    the caller made, which ``tell`` clips by default (``check_points=None``). The planner
    runs cma on genotypes (no transformation) and tells it only ``ask``'s samples, so it
    calls ``tell(..., check_points=False)``: the same updates bit for bit (tested), and 1-8 %
    less of ``plan()`` (measured with ``benchmarks/compare_commits.py``). Tell a strategy
    from here a solution it did not sample only with ``check_points=True``.

    Args:
        x0: The initial genotype, shape ``(N,)``.
        sigma0: The initial step size.
        opts: The options; ``randn`` (a callable) and ``seed`` may change from call to call,
            the others are part of the key.
    """
    import cma

    per_call = {"randn", "seed"}
    fixed = tuple(sorted((k, repr(v)) for k, v in opts.items() if k not in per_call))
    key = (len(x0), fixed)
    evaluated = _EVALUATED_OPTIONS.get(key)
    if evaluated is None:
        es = cma.CMAEvolutionStrategy(x0, sigma0, opts)
        _EVALUATED_OPTIONS[key] = copy.deepcopy(
            {k: v for k, v in es.opts.items() if k not in per_call})
    else:
        given = copy.deepcopy(evaluated)
        given.update((k, opts[k]) for k in per_call if k in opts)
        es = cma.CMAEvolutionStrategy(x0, sigma0, given)
    es.sent_solutions = cma.evolution_strategy.get_CMASolutionDict(False)()
    return es


def box_transform(genotypes: np.ndarray, lb: float, ub: float) -> np.ndarray:
    """cma's box-constraint transformation (``BoxConstraintsLinQuadTransformation``, the one
    its ``bounds`` option applies) of a whole population at once.

    The identity inside ``[lb + a, ub - a]``, quadratic in the margins of width ``a`` and
    periodic (mirrored) outside, so every phenotype lies in ``[lb, ub]``. The same
    operations in the same order as cma's per-solution code, so the values are equal bit
    for bit (tested against cma).

    Args:
        genotypes: Shape ``(λ, N)``.
        lb, ub: The bounds of every coordinate (metres here), ``lb < ub``.

    Returns:
        The phenotypes, a new array of shape ``(λ, N)``.
    """
    from cma.transformations import linquad_margin_width

    y = np.array(genotypes, dtype=float)
    al = min((ub - lb) / 2, linquad_margin_width(lb))
    au = min((ub - lb) / 2, linquad_margin_width(ub))
    far = (y < lb - 2 * al - (ub - lb) / 2.0) | (y > ub + 2 * au + (ub - lb) / 2.0)
    if far.any():  # shift by whole periods into the invertible domain
        r = 2 * (ub - lb + al + au)
        s = lb - 2 * al - (ub - lb) / 2.0
        y[far] -= r * ((y[far] - s) // r)
    idx = y > ub + au  # mirror at the margins
    y[idx] -= 2 * (y[idx] - ub - au)
    idx = y < lb - al
    y[idx] += 2 * (lb - al - y[idx])
    idx = y < lb + al  # the quadratic margins
    y[idx] = lb + (y[idx] - (lb - al)) ** 2 / 4 / al
    idx = y > ub - au
    y[idx] = ub - (y[idx] - (ub + au)) ** 2 / 4 / au
    return y
