"""The wheel, not the checkout: build it, install it into a clean virtual environment,
and run `btc check` on an example there.  An editable install can hide a packaging
mistake (a missing grammar or stdlib file, a bare top-level module)."""

import subprocess
import sys
import venv

import pytest
from conftest import EXAMPLES, ROOT


@pytest.mark.slow
def test_wheel_installs_and_runs_in_a_clean_environment(tmp_path):
    dist = tmp_path / "dist"
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(dist), str(ROOT)],
        check=True,
        cwd=tmp_path,
    )
    (wheel,) = dist.glob("btc-*.whl")
    env = tmp_path / "env"
    venv.create(env, with_pip=True)
    py = env / "bin" / "python"
    subprocess.run([str(py), "-m", "pip", "install", "-q", str(wheel)], check=True, cwd=tmp_path)
    out = subprocess.run(
        [str(env / "bin" / "btc"), "check", str(EXAMPLES / "cartpole.bt")],
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert out.returncode == 0, out.stderr
    assert "derivation graph at depth 3: 17 nodes" in out.stdout
    probe = "import importlib.util as u; print([m for m in ('compiler', 'runtime', 'stdlib', 'grammar') if u.find_spec(m)])"
    bare = subprocess.run([str(py), "-c", probe], capture_output=True, text=True, cwd=tmp_path)
    assert bare.stdout.strip() == "[]"
    version = subprocess.run(
        [
            str(py),
            "-c",
            "import btc, btc.runtime.train.pipeline; from importlib.metadata import version; print(btc.__version__, version('btc'))",
        ],
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    import btc

    assert version.stdout.split() == [btc.__version__, btc.__version__], version.stderr
