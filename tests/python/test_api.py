"""What a new user meets first: __version__ from the project's version, a namespace with only
the public API, and a missing numpy that says which interpreter and package."""
import os
import re
import subprocess
import sys

import pytest

import softmpc
from conftest import cli

SOURCE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..")


def test_version_is_the_projects(softmpc_bin):
    with open(os.path.join(SOURCE, "CMakeLists.txt")) as f:
        version = re.search(r"project\(softmpc\s+VERSION\s+([0-9.]+)", f.read()).group(1)
    assert softmpc.__version__ == version
    code, out, _ = cli(softmpc_bin, "--version")
    assert code == 0 and out.split()[1] == softmpc.__version__


def test_the_namespace_is_the_public_api():
    names = set(dir(softmpc))
    assert not names & {"np", "os", "json", "tempfile", "types", "sys", "time", "Components"}
    public = {n for n in names if not n.startswith("_")}
    assert public <= set(softmpc.__all__) | {"bridge"}, public - set(softmpc.__all__)
    assert all(hasattr(softmpc, n) for n in softmpc.__all__)
    assert "run" in softmpc.__all__ and "ClampWarning" in softmpc.__all__


BLOCK_NUMPY = "import sys; sys.modules['numpy'] = None; {before}import softmpc"


@pytest.mark.parametrize("executable", [None, "/opt/elsewhere/bin/python3"])
def test_a_missing_numpy_names_the_interpreter_and_the_package(executable):
    before = "" if executable is None else f"sys.executable = {executable!r}; "
    p = subprocess.run([sys.executable, "-c", BLOCK_NUMPY.format(before=before)],
                       capture_output=True, text=True)
    assert p.returncode != 0
    last = p.stderr.strip().splitlines()[-1]
    assert last.startswith("ModuleNotFoundError: softmpc needs numpy"), p.stderr
    assert "python3-numpy" in last and "apt-get install python3-numpy" in last
    assert (executable or sys.executable) in last
    if executable is not None:  # another interpreter: the one softmpc was built for is named
        assert f"softmpc was built for {sys.executable}: run it with {sys.executable}" in last
