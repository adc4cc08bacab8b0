"""Quasi-static nonlinear solves: petsc4py SNES on a UFL residual, and adaptive load stepping.

Knows nothing of fabrics: a material plugs in through three hooks, ``pre_assemble(u)`` (update the
trial quadrature state from u before each assembly), ``on_commit(t)`` (accept the state of a
converged step) and ``on_revert()`` (go back to the last committed state).
"""
from __future__ import annotations

import dataclasses
import itertools
import math
import time

import numpy as np
import ufl
import dolfinx.fem.petsc
from petsc4py import PETSc

from .. import checks, compat, interrupts

_REASONS = {}
for _name, _val in vars(PETSc.SNES.ConvergedReason).items():
    if not _name.startswith("_") and isinstance(_val, int):
        _REASONS.setdefault(_val, _name)
_PREFIXES = itertools.count()


#: linear solvers a scene can ask for: "ldlt" (MUMPS LDLᵀ when the tangent is symmetric — the
#: total form — else LU) or "lu"
LINEAR_SOLVERS = ("ldlt", "lu")


def symmetric_solve(linear_solver: str, material) -> bool:
    """SNESProblem's ``symmetric``: "ldlt" asked for and the material's tangent symmetric."""
    checks.choice("linear_solver", linear_solver, LINEAR_SOLVERS)
    return linear_solver == "ldlt" and bool(getattr(material, "tangent_is_symmetric", False))


def reason_text(reason: int) -> str:
    """Name of a SNES converged reason code, e.g. -5 -> 'DIVERGED_MAX_IT'."""
    return _REASONS.get(int(reason), f"UNKNOWN({int(reason)})")


class SolverFailure(RuntimeError):
    """Load stepping gave up. Attributes: step, t (load tried), dt, reason (text), last_good_t,
    history (the converged steps before the failure)."""

    def __init__(self, message, *, step, t, dt, reason, last_good_t, history):
        super().__init__(message)
        self.step, self.t, self.dt, self.reason = step, t, dt, reason
        self.last_good_t, self.history = last_good_t, history


@dataclasses.dataclass
class NewtonResult:
    """Outcome of one SNES solve; residual_norms are |F| [N] at iterations 0..iterations."""
    converged: bool
    iterations: int
    reason: str
    residual_norms: list


def _check(name, value, lo, hi, lo_closed=True, hi_closed=False):
    return checks.number(name, value, lo, hi, lo_open=not lo_closed, hi_open=not hi_closed)


#: PETSc options whose values are checked before a solver is made: name -> (integer?, lo, hi)
PETSC_OPTION_RANGES = {
    "snes_max_it": (True, 1, 100_000), "snes_max_funcs": (True, 1, 10**8),
    "snes_max_fail": (True, 0, 10**6), "snes_linesearch_max_it": (True, 1, 1000),
    "ksp_max_it": (True, 1, 10**7), "ksp_gmres_restart": (True, 1, 10**5),
    "snes_rtol": (False, 0.0, 1.0), "snes_stol": (False, 0.0, 1.0),
    "snes_atol": (False, 0.0, 1e30), "ksp_rtol": (False, 0.0, 1.0),
    "ksp_atol": (False, 0.0, 1e30), "ksp_divtol": (False, 1.0, 1e300),
    "snes_linesearch_damping": (False, 0.0, 10.0),
}


def check_petsc_options(options) -> dict:
    """The options as a dict {name: value} (names without a leading '-'), each value None, a
    bool, a number or text; ValueError naming the option when a value is not finite or, for the
    options of PETSC_OPTION_RANGES, not a number in its range."""
    if options is None:
        return {}
    try:
        items = dict(options).items()
    except (TypeError, ValueError):
        raise ValueError(f"petsc_options must be a dict or (name, value) pairs, got {options!r}") from None
    out = {}
    for k, v in items:
        name = str(k).lstrip("-")
        if not name or not name.replace("_", "").isalnum():
            raise ValueError(f"PETSc option name must be letters, digits and '_', got {k!r}")
        if v is not None and not isinstance(v, (bool, int, float, str)):
            raise ValueError(f"PETSc option {name}: value must be text or a number, got {v!r}")
        text = "" if v is None else str(v).strip()
        try:
            num = float(text)
        except ValueError:
            num = None
        if num is not None and not math.isfinite(num):
            raise ValueError(f"PETSc option {name} must be finite, got {v!r}")
        rng = PETSC_OPTION_RANGES.get(name)
        if rng is not None:
            integer, lo, hi = rng
            if num is None or (integer and num != int(num)):
                raise ValueError(f"PETSc option {name} must be {'an integer' if integer else 'a number'} "
                                 f"in [{lo:g}, {hi:g}], got {v!r}")
            (checks.integer if integer else checks.number)(f"PETSc option {name}",
                                                            int(num) if integer else num, lo, hi)
        out[name] = v
    return out


class SNESProblem:
    """Newton (petsc4py SNES) on ``F(u; v) = 0`` with Dirichlet ``bcs``; forms compiled once.

    F: UFL residual form [N] (linear in the test function); u: the unknown Function (its values are
    the SNES solution vector); J: Jacobian form (default ``ufl.derivative(F, u)``).
    pre_assemble: callable(u) run after u takes the iterate and before every residual and Jacobian
    assembly at a new iterate (a material updates its quadrature state there).
    petsc_options: dict of PETSc options without the prefix (e.g. {"snes_monitor": None,
    "snes_linesearch_type": "bt"}); they override the defaults: newtonls with basic line search,
    direct LU (MUMPS if PETSc has it); with ``symmetric=True`` (a symmetric tangent, e.g.
    ``FabricMaterial.tangent_is_symmetric``) and MUMPS, LDLᵀ instead (Cholesky with pivoting,
    indefinite tangents allowed; about 1.6x faster factorisations at 100k cells) with MUMPS's
    null-pivot detection on (ICNTL(24) = 1): without it, a dry fabric (E_M = 0, G_reg = 0) started
    from the exactly singular tangent in displacement control failed on 2 ranks with PETSc 3.22
    (huge first Newton steps, then a NaN residual), where LU and LDLᵀ with ICNTL(24) pass.
    Stopping: |F| < rtol |F0|, or |F| < atol = rtol_abs * force_scale_N [N] (force_scale_N: a
    characteristic force of the problem, e.g. the yarn rigidity), or after max_it iterations
    (diverged); stol (step norm) 0 by default.
    """

    def __init__(self, F, u, bcs=(), J=None, *, pre_assemble=None, petsc_options=None,
                 force_scale_N: float = 1.0, rtol: float = 1e-10, rtol_abs: float = 1e-10,
                 stol: float = 0.0, max_it: int = 25, form_compiler_options=None,
                 jit_options=None, prefix: str | None = None, symmetric: bool = False):
        _check("force_scale_N", force_scale_N, 0.0, math.inf, lo_closed=False)
        _check("rtol", rtol, 0.0, 1.0)
        _check("rtol_abs", rtol_abs, 0.0, 1.0)
        _check("stol", stol, 0.0, 1.0)
        checks.integer("max_it", max_it, 1)
        if pre_assemble is not None and not callable(pre_assemble):
            raise ValueError("pre_assemble must be None or a callable(u)")
        self.u = u
        self.bcs = list(bcs)
        self.pre_assemble = pre_assemble
        V = u.function_space
        if J is None:
            J = ufl.derivative(F, u, ufl.TrialFunction(V))
        self._F = compat.form(F, form_compiler_options, jit_options)
        self._J = compat.form(J, form_compiler_options, jit_options)
        self._b = dolfinx.fem.petsc.create_vector(self._F)
        self._A = dolfinx.fem.petsc.create_matrix(self._J)
        self._uvec = compat.petsc_vec(u)
        self.comm = V.mesh.comm
        self.atol = rtol_abs * force_scale_N
        self.residual_norms: list = []
        self._x_last = None

        self.prefix = prefix or f"fdx_snes{next(_PREFIXES)}_"
        opts = {"snes_type": "newtonls", "snes_linesearch_type": "basic",
                "ksp_type": "preonly", "pc_type": "lu"}
        checks.boolean("symmetric", symmetric)
        if PETSc.Sys.hasExternalPackage("mumps"):
            opts["pc_factor_mat_solver_type"] = "mumps"
            if symmetric:
                opts["pc_type"] = "cholesky"
                opts["mat_mumps_icntl_24"] = 1      # null-pivot detection (see the docstring)
        elif self.comm.size > 1 and PETSc.Sys.hasExternalPackage("superlu_dist"):
            opts["pc_factor_mat_solver_type"] = "superlu_dist"
        for k, v in check_petsc_options(petsc_options).items():
            opts[k] = v
        snes = PETSc.SNES().create(self.comm)
        snes.setOptionsPrefix(self.prefix)
        snes.setFunction(self._residual, self._b)
        snes.setJacobian(self._jacobian, self._A)
        snes.setTolerances(rtol=rtol, atol=self.atol, stol=stol, max_it=int(max_it))
        db = PETSc.Options()
        for k, v in opts.items():
            db[self.prefix + k] = "" if v is None else (
                ("true" if v else "false") if isinstance(v, bool) else v)
        snes.setFromOptions()
        snes.getKSP().setFromOptions()
        for k in opts:
            # the factor matrix's options (mat_mumps_icntl_*, ...) and those of the subdomain
            # solvers of a domain decomposition (sub_*) are read when the preconditioner is
            # first set up, after this: they stay (the prefix is this problem's own)
            if not str(k).startswith(("mat_", "sub_")):
                db.delValue(self.prefix + k)
        snes.setMonitor(self._monitor)
        self.snes = snes

    @property
    def linear_solver(self) -> str:
        """The linear solver of the Newton steps, e.g. 'preonly/cholesky (mumps)'."""
        ksp = self.snes.getKSP()
        pc = ksp.getPC()
        try:
            pkg = pc.getFactorSolverType()
        except PETSc.Error:
            pkg = None
        return f"{ksp.getType()}/{pc.getType()}" + (f" ({pkg})" if pkg else "")

    # ------------------------------------------------------------------------ SNES callbacks
    def _monitor(self, snes, it, fnorm):
        self.residual_norms.append(float(fnorm))
        interrupts.check(self.comm, "in a Newton iteration")    # collective: every rank here

    def _update(self, x):
        """u <- x (with ghosts), then pre_assemble(u)."""
        # x may be a SNES work vector (line search): its ghosts are stale, and apply_lifting
        # reads them through x0, so update them too.
        x.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)
        if x.handle != self._uvec.handle:
            x.copy(self._uvec)
        self._uvec.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)
        if self.pre_assemble is not None:
            self.pre_assemble(self.u)
        self._x_last = x.array_r.copy()

    def _residual(self, snes, x, b):
        self._update(x)
        with b.localForm() as bl:
            bl.set(0.0)
        dolfinx.fem.petsc.assemble_vector(b, self._F)
        compat.apply_lifting(b, [self._J], bcs=[self.bcs], x0=[x], alpha=-1.0)
        b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        compat.set_bc(b, self.bcs, x, -1.0)

    def _jacobian(self, snes, x, A, P):
        # SNES evaluates F at x first; update again only if x has changed since (local test,
        # but the decision must be collective: any rank changed -> all update).
        changed = self._x_last is None or not np.array_equal(self._x_last, x.array_r)
        if self.comm.allreduce(changed):
            self._update(x)
        A.zeroEntries()
        dolfinx.fem.petsc.assemble_matrix(A, self._J, bcs=self.bcs)
        A.assemble()
        if P is not None and P.handle != A.handle:
            P.zeroEntries()
            dolfinx.fem.petsc.assemble_matrix(P, self._J, bcs=self.bcs)
            P.assemble()

    # ------------------------------------------------------------------------------- solving
    def solve(self) -> NewtonResult:
        """Newton from the current u; u holds the last iterate afterwards (converged or not)."""
        self.residual_norms = []
        self._x_last = None
        self._uvec.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)
        self.snes.solve(None, self._uvec)
        self._uvec.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)
        r = self.snes.getConvergedReason()
        return NewtonResult(r > 0, int(self.snes.getIterationNumber()), reason_text(r),
                            list(self.residual_norms))

    def destroy(self):
        """Free the PETSc objects."""
        for obj in (self.snes, self._A, self._b):
            obj.destroy()


def solve_load_path(problem, set_load, t_end, dt0, *, t0: float = 0.0, dt_min=None, dt_max=None,
                    grow: float = 1.5, cut: float = 0.5, max_cutbacks: int = 6,
                    easy_iterations: int = 4, stall_cutbacks: int | None = 25,
                    stall_fraction: float = 1e-2, on_commit=None, on_revert=None, monitor=None,
                    log=print, quiet: bool = False):
    """Drive the load parameter t from t0 to t_end with adaptive steps; returns the history.

    set_load(t): puts the loads/boundary values of load level t in place (called before each
    attempt). After a converged step: on_commit(t), then monitor(record). After a failed attempt:
    u back to the last converged values, on_revert(), dt *= cut. After a step that converged in
    <= easy_iterations: dt = min(grow * dt, dt_max). More than max_cutbacks consecutive cutbacks,
    or dt < dt_min: set_load(last good t) and SolverFailure. Stall test: more than
    stall_cutbacks cutbacks in all (consecutive or not) while t advances by less than
    stall_fraction·(t_end − t0) fail too — the Zeno crawl towards a limit point or a singular
    tangent, where each halved step converges and the grown next one does not, so no run of
    consecutive cutbacks ever ends it (stall_cutbacks=None: no stall test).
    history: one dict per converged step: step, t, dt, iterations, reason, residual_norms,
    cutbacks (failed attempts before it), wall_time_s. log(str) prints one line per step (rank 0).
    An interrupt (fabric_dolfinx.interrupts) puts the last converged state back and raises
    Interrupted with ``last_good_t`` and ``history``.
    """
    _check("t_end", t_end, t0, math.inf, lo_closed=False)
    _check("dt0", dt0, 0.0, math.inf, lo_closed=False)
    dt_max = (t_end - t0) if dt_max is None else _check("dt_max", dt_max, 0.0, math.inf, False)
    dt_min = 0.0 if dt_min is None else _check("dt_min", dt_min, 0.0, min(dt0, dt_max), True, True)
    _check("grow", grow, 1.0, math.inf)
    _check("cut", cut, 0.0, 1.0, lo_closed=False)
    for name, v in (("max_cutbacks", max_cutbacks), ("easy_iterations", easy_iterations),
                    ("stall_cutbacks (or None)", 0 if stall_cutbacks is None else stall_cutbacks)):
        checks.integer(name, v, 0)
    _check("stall_fraction", stall_fraction, 0.0, 1.0, lo_closed=False, hi_closed=True)
    say = (lambda s: None) if (quiet or problem.comm.rank != 0 or log is None) else log

    u = problem.u
    committed = u.x.array.copy()
    t, dt = float(t0), float(min(dt0, dt_max))
    eps = 1e-12 * (t_end - t0)
    history, step, cutbacks = [], 0, 0
    stall_dt = stall_fraction * (t_end - t0)
    anchor_t, stall_cuts = t, 0          # the stall window: cutbacks since t last advanced stall_dt
    t_start = time.perf_counter()
    while t_end - t > eps:
        dt_try = t_end - t if t + dt >= t_end - eps else dt
        set_load(t + dt_try)
        try:
            interrupts.check(problem.comm, "between load steps")
            res = problem.solve()
        except interrupts.Interrupted as exc:
            # back to the last converged state before the run ends
            u.x.array[:] = committed
            if on_revert is not None:
                on_revert()
            set_load(t)
            exc.last_good_t, exc.history = t, history
            raise
        if res.converged:
            t = t_end if dt_try == t_end - t else t + dt_try
            step += 1
            committed[:] = u.x.array
            if on_commit is not None:
                on_commit(t)
            wall = time.perf_counter() - t_start
            rec = {"step": step, "t": t, "dt": dt_try, "iterations": res.iterations,
                   "reason": res.reason, "residual_norms": res.residual_norms,
                   "cutbacks": cutbacks, "wall_time_s": wall}
            history.append(rec)
            if monitor is not None:
                monitor(rec)
            say(f"step {step:4d}  t={t:.6g}  dt={dt_try:.3g}  its={res.iterations}  "
                f"{res.reason}  {wall:.2f} s")
            cutbacks = 0
            if t - anchor_t >= stall_dt:
                anchor_t, stall_cuts = t, 0
            dt = min(dt_try * grow, dt_max) if res.iterations <= easy_iterations else dt_try
            t_start = time.perf_counter()
            continue
        u.x.array[:] = committed
        if on_revert is not None:
            on_revert()
        cutbacks += 1
        stall_cuts += 1
        dt = dt_try * cut
        stalled = stall_cutbacks is not None and stall_cuts > stall_cutbacks
        if cutbacks > max_cutbacks or dt < dt_min or stalled:
            set_load(t)
            if cutbacks > max_cutbacks:
                why = f"{cutbacks - 1} consecutive cutbacks (max_cutbacks={max_cutbacks})"
            elif dt < dt_min:
                why = f"dt={dt:.3g} < dt_min={dt_min:.3g}"
            else:
                why = (f"a stall: {stall_cuts - 1} cutbacks while the load advanced only "
                       f"{t - anchor_t:.3g} from t={anchor_t:.6g}, less than "
                       f"stall_fraction·(t_end − t0) = {stall_dt:.3g} (stall_cutbacks="
                       f"{stall_cutbacks}; a limit point or a singular tangent just ahead?)")
            raise SolverFailure(
                f"load step {step + 1}: no convergence at load t={t + dt_try:.6g} "
                f"(dt={dt_try:.3g}, {res.iterations} iterations, SNES reason {res.reason}) "
                f"after {why}; last converged load t={t:.6g}",
                step=step + 1, t=t + dt_try, dt=dt_try, reason=res.reason, last_good_t=t,
                history=history)
        say(f"step {step + 1:4d}  t={t + dt_try:.6g}  dt={dt_try:.3g}  failed ({res.reason}, "
            f"{res.iterations} its): cut back to dt={dt:.3g}")
    return history


def solve_with_stops(problem, set_load, stops, dt0, *, t0: float = 0.0, next_dt=None,
                     on_stop=None, **kwargs):
    """:func:`solve_load_path` through each load level of ``stops`` in turn, landing on each one
    exactly; returns the whole history.

    stops : increasing load levels > t0 (the last is the end of the path). next_dt(history, dt)
    -> the first step of the next segment from the segment just solved (default: dt unchanged).
    on_stop(t) runs after each stop is reached. kwargs go to solve_load_path (SolverFailure
    propagates, the history of the converged steps in it)."""
    stops = [float(s) for s in stops]
    if not stops or any(b <= a for a, b in zip([float(t0)] + stops, stops)):
        raise ValueError(f"stops must be increasing load levels > t0 = {t0}, got {stops!r}")
    history, t, dt = [], float(t0), dt0
    for stop in stops:
        hist = solve_load_path(problem, set_load, stop, dt, t0=t, **kwargs)
        history += hist
        t = stop
        if next_dt is not None and hist:
            dt = next_dt(hist, dt)
        if on_stop is not None:
            on_stop(stop)
    return history
