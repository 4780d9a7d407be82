import os

# Single-threaded BLAS, as on the benchmark machine (threaded BLAS made small fits 13x slower here).
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MUJOCO_GL", "egl")
