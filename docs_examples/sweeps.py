"""A sweep over angles and thicknesses on a process pool; failures are recorded per point."""
from ngf_spectral.io.sweep import grid, incline_point, sweep

points = grid(theta_deg=[22.0, 24.0, 26.0, 34.0], H_over_d=[5.0, 20.0])

if __name__ == "__main__":  # process pools on macOS/Windows re-import this file
    result = sweep(incline_point, points)  # ProcessPoolExecutor, min(2, cpu count) workers
    for o in result.outcomes:  # in input order
        print(o.parameters, o.status, o.result["Fr"] if o.ok else o.error_type)
    assert result.n_failed == 2  # theta = 34 deg > theta_2: NoSteadyStateError, recorded
    # On a dask cluster, unchanged (dask is not a dependency of ngf_spectral):
    #   from dask.distributed import Client
    #   result = sweep(incline_point, points, executor=Client("tcp://scheduler:8786").get_executor())
