"""The one status decision (heaptransient.run.status): each status carries its own times and no other."""

from heaptransient.run import status as run_status
from heaptransient.run.result import Result


def test_a_result_keeps_only_the_times_of_its_status():
    fields = dict(
        scene=None, pde=None, times=None, z=None, u=None, diagnostics={}, storage=None, solver_info={}, phases=[]
    )
    times = dict(t_steady=1.0, t_arrest=2.0, t_accel=12.5, accel_depth=3.0, surface_acceleration=0.1)
    for status, own in run_status.OWN_TIMES.items():
        result = Result(status=status, **fields, **times)
        run_status.keep_own_times(result)
        assert {k for k in times if getattr(result, k) is not None} == set(own), status
    for status in ("unfinished", "nucleated", "interrupted"):
        result = Result(status=status, **fields, **times)
        run_status.keep_own_times(result)
        assert all(getattr(result, k) is None for k in times), status
