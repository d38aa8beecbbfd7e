"""A sweep on a real dask.distributed cluster (pip install ".[dask]"): the serial outcomes, in order."""
from dask.distributed import Client, LocalCluster

from ngf_spectral.io.sweep import SerialExecutor, grid, incline_point, sweep

points = grid(theta_deg=[22.0, 24.0, 26.0, 34.0], H_over_d=[5.0, 20.0])

if __name__ == "__main__":
    # On a cluster of your own: Client("tcp://scheduler:8786"); here two local worker processes.
    with LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None) as cluster, Client(cluster) as client:
        result = sweep(incline_point, points, executor=client.get_executor(), quiet=True)
    serial = sweep(incline_point, points, executor=SerialExecutor(), quiet=True)
    assert [o.parameters for o in result.outcomes] == points  # input order
    assert [o.status for o in result.outcomes] == [o.status for o in serial.outcomes]
    assert [o.result for o in result.outcomes] == [o.result for o in serial.outcomes]  # bit for bit
    print(f"{len(result)} points on a dask cluster, {result.n_failed} failed (theta = 34 deg > theta_2)")
