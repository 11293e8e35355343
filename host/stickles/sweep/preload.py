"""A Dask worker preload that builds the kernel before the worker takes tasks:

    dask worker tcp://HOST:8786 --nthreads 1 --preload stickles.sweep.preload

The device is the PYOPENCL_CTX variable's, else the default OpenCL device.
"""

from .dask import warm_up


def dask_setup(worker) -> None:
    """Called by the worker as it starts."""
    warm_up()
