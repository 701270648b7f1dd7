"""A ``rheology=nonlocal`` scene in the one fixed-surface run: its recorder and event monitor.

:func:`heaptransient.run.simulation.simulate` runs the fluidity column
(:class:`~heaptransient.fluidity.heap.HeapFluidityPDE`, solver ``heap-fluidity``) as it runs a
fixed column — one phase of :mod:`heaptransient.run.driver` with the same stored times, steady
stop, interrupts and status logic (:mod:`heaptransient.run.status`). Two pieces know the
fluidity: :class:`FluidityRecorder` stores the pair of fields (u, g) and diagnoses it
(:mod:`heaptransient.run.fluidity_diagnostics`), and :class:`FluidityRunMonitor` watches the
velocities (not the fluidity) for the arrest and the surface acceleration.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from heaptransient.run import fluidity_diagnostics
from heaptransient.run.events import FixedRunMonitor
from heaptransient.run.recorder import FixedRecorder


class FluidityRecorder(FixedRecorder):
    """The recorder of a fluidity column: the fields (u, g) as a py-pde collection, diagnosed state by state."""

    fields = fluidity_diagnostics.FIELDS

    def __init__(self, eq: Any, interrupts: Any, storage: Any = None) -> None:
        super().__init__(eq, interrupts, storage)
        self.block = 1

    def make_field(self, eq: Any, profile: np.ndarray) -> Any:
        state = eq.make_state()
        state.data[...] = profile
        return state

    def measure(self, eq: Any, u: np.ndarray, t: float) -> Any:
        return None

    def diagnose(self, eq: Any, profiles: list, times: list, measured: list) -> dict[str, Any]:
        return fluidity_diagnostics.diagnose_rows(eq, np.array(profiles))


class FluidityRunMonitor(FixedRunMonitor):
    r""":class:`~heaptransient.run.events.FixedRunMonitor` on the state y = (u, g): the arrest by the flow the fluidity allows.

    The flow speed is :math:`\min(\max_i|u_i|,\; \mu_2 D \max_i g_{+,i})`: a velocity is the integral of
    γ̇ = μ g over the depth, so where g has collapsed only the regularisations' creep is left — the
    walls' sign carries a stopped pile's weight at u of a few uε (24 uε near θc in
    benchmarks/fluidity_threshold.py, above the arrest level 10 uε: by max|u| alone such a pile ran to
    t_end ``unfinished``, or, before the fluidity's residual was relative, ended ``steady``).
    """

    def __init__(self, eq: Any, y_start: np.ndarray, t_start: float = 0.0) -> None:
        self._y = np.ravel(y_start)
        self._n = eq.cells // 2  # the velocities: the first half of y
        self._bound = eq.operator.law.mu_2 * eq.layer_depth
        super().__init__(eq, self._y[: self._n], t_start, creep=eq.creep_velocity)

    def _flow_speed(self, u: np.ndarray, g: np.ndarray) -> float:
        return min(float(np.max(np.abs(u))), self._bound * max(float(np.max(g)), 0.0))

    def speed(self, u: np.ndarray) -> float:
        return self._flow_speed(u, self._y[self._n :])

    def final_speed(self, result: Any) -> float:
        return self._flow_speed(result.u[-1], result.g[-1])

    def arrest_note(self, result: Any) -> str | None:
        """Where the local law's closed form flows, the non-local law's own reason to stop: its threshold.

        Without walls the incline's stopping thickness; between walls the heap's threshold θc when the
        slope is below it, else (a layer on a rigid bottom above θc) the layer's thickness: it is
        too thin to flow, as on an incline, and a deep pile at the same slope would flow.
        """
        eq: Any = self.eq  # a HeapFluidityPDE
        cf = eq.steady
        if cf.regime not in ("pile", "plane"):
            return None
        flows = f"the local law's closed form flows here (V_surf = {cf.v_surf:.3g}), the non-local law stops the layer"
        th = result.thresholds()
        if "h_stop" in th:  # an incline without walls
            h_stop = th["h_stop"]
            limit = "none" if h_stop is None else f"{h_stop:.4g}"
            return f"{flows}: the layer (h = {eq.layer_depth:.4g}) is not thicker than its h_stop = {limit}"
        if eq.theta_deg < th["theta_c_deg"] or eq.scene.bottom.depth is None:
            return (
                f"{flows}: θ = {eq.theta_deg:.4g}° is below its flow threshold θc = {th['theta_c_deg']:.4g}° "
                f"(h_c = {th['h_c']:.4g}; thresholds in the summary)"
            )
        return (
            f"{flows}: the layer on the rigid bottom (h = {eq.layer_depth:.4g}) is too thin to flow at θ = "
            f"{eq.theta_deg:.4g}°, though above the deep pile's threshold θc = {th['theta_c_deg']:.4g}° "
            "(an incline's stopping thickness, which the walls' friction raises)"
        )

    def __call__(self, y0: np.ndarray, t0: float, y1: np.ndarray, t1: float) -> str | None:
        n = self._n
        self._y = np.ravel(y1)
        return super().__call__(np.ravel(y0)[:n], t0, self._y[:n], t1)

    def surface_acceleration(self, u: np.ndarray, t: float) -> float:
        """dV_surf/dt of the state last seen: :meth:`surface_value` of M⁻¹F's velocity rows."""
        eq: Any = self.eq
        n = self._n
        return self.surface_value(eq.rate(self._y, t)[:n] / eq.mass[:n])

    def surface_value(self, values: np.ndarray) -> float:
        """The surface value of cell values on the velocity's cells (the column's extrapolation to z = 0)."""
        return float(self.eq.grid.surface_value(values))
