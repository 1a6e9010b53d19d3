"""`cmake --install` puts a working package into the interpreter's site-packages layout under
the prefix, reading the installed config/ (not the build tree's)."""
import os
import subprocess
import sys


def test_installed_package_imports_and_finds_its_config(tmp_path):
    build = os.environ["SOFTMPC_BUILD_DIR"]
    site = os.environ["SOFTMPC_PYTHON_INSTALL_DIR"]
    prefix = tmp_path / "prefix"
    p = subprocess.run(["cmake", "--install", build, "--prefix", str(prefix)],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    env = {k: v for k, v in os.environ.items() if k != "SOFTMPC_DATA_DIR"}
    env["PYTHONPATH"] = str(prefix / site)
    code = ("import softmpc, numpy as np; "
            "m = softmpc.ArmModel.load('config/arms/sopra.yaml'); "
            "print(softmpc.__file__); print(softmpc.DATA_DIR); print(m.path); "
            "print(m.at(np.zeros(m.nq))['tip'][2])")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                       cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    module, data_dir, arm, tip_z = p.stdout.split("\n")[:4]
    assert module.startswith(str(prefix / site / "softmpc"))
    assert data_dir == str(prefix / "share" / "softmpc")
    assert arm == str(prefix / "share" / "softmpc" / "config" / "arms" / "sopra.yaml")
    assert abs(float(tip_z) + 0.29) < 1e-12  # the straight SoPrA arm: tip 0.29 m below the base
