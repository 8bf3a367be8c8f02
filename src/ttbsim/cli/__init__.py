"""The command line: one module per command, each a thin shell over the Python API (ttbsim).

BLAS threads are held to one by ``ttbsim.pipeline.run_batch`` itself (threadpoolctl), for the command
line, sweep workers and notebooks alike.
"""
