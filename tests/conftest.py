import atexit
import os
import shutil
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
os.environ.setdefault("XLA_FLAGS", "--xla_cpu_multi_thread_eigen=false")
if not os.environ.get("DISPLAY"):   # MuJoCo's renderer headless, whichever module imports it first
    os.environ.setdefault("MUJOCO_GL", "egl")

# Many tests build a fresh trainer of the same tiny config, in this process or in a train.py
# subprocess, and so compile the same programs again. A compilation cache that lives only for
# this test session compiles each program once; every test still runs all it runs. Each
# pytest-xdist worker gets a folder of its own, shared with the train.py processes its tests
# start (JAX reads an entry it cannot load as a miss and compiles). A cache the caller set up
# is left alone.
_base = os.environ.get("FLIPBOT_JAX_TEST_XLA_CACHE")
if _base is None and "JAX_COMPILATION_CACHE_DIR" not in os.environ:
    _base = tempfile.mkdtemp(prefix="flipbot_jax_test_xla_cache_")
    atexit.register(shutil.rmtree, _base, ignore_errors=True)
    os.environ["FLIPBOT_JAX_TEST_XLA_CACHE"] = _base
if _base is not None:
    os.environ["JAX_COMPILATION_CACHE_DIR"] = os.path.join(
        _base, os.environ.get("PYTEST_XDIST_WORKER", "main"))
    os.environ.setdefault("JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS", "0.2")
