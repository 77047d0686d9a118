"""A non-editable install (issue 17 item 1): ``pip install .`` into a fresh venv, run from another folder;
generate, simulate and restitution on a user's scene file write beside the user and into the private
cache, and nothing is written into site-packages."""

import os
import shutil
import site
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
LEG = ROOT / "scenes" / "examples" / "leg.toml"


def _tree(folder: Path) -> dict[str, tuple[int, int]]:
    """Every file and folder under ``folder`` (compiled bytecode included) with its size and mtime."""
    return {str(p.relative_to(folder)): (p.stat().st_size, p.stat().st_mtime_ns) for p in folder.rglob("*")}


@pytest.mark.slow
def test_a_non_editable_install_writes_nothing_into_site_packages(tmp_path):
    """Measured ~2 min on 2 busy cores: the install, and the leg scene generated twice (once by
    ``generate`` into ./generated, once on demand into the cache by ``simulate``)."""
    source = tmp_path / "source"   # a copy, so that the build's own files stay out of the work tree
    shutil.copytree(ROOT, source, ignore=shutil.ignore_patterns(".git", ".venv*", "build", "*.egg-info",
                                                               "__pycache__", "report", "*-report"))
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    python = venv / "bin" / "python"
    purelib = Path(subprocess.run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                                  check=True, capture_output=True, text=True).stdout.strip())
    # the dependencies (casadi, sympy, numpy, ...) from the running environment, after the venv's own
    # site-packages, instead of a download; selfimpact itself comes only from the non-editable install
    (purelib / "zz_selfimpact_test_dependencies.pth").write_text("\n".join(site.getsitepackages()) + "\n")
    subprocess.run([str(python), "-m", "pip", "install", "-q", "--no-deps", str(source)], check=True)
    installed = purelib / "selfimpact"
    assert (installed / "generated" / "paper" / "paper_casadi.py").is_file()

    user, home = tmp_path / "user", tmp_path / "home"
    user.mkdir()
    home.mkdir()
    (user / "leg.toml").write_text(LEG.read_text())
    env = {**os.environ, "HOME": str(home), "XDG_CACHE_HOME": str(home / ".cache"),
           "PATH": f"{venv / 'bin'}{os.pathsep}{os.environ['PATH']}"}
    env.pop("PYTHONPATH", None)

    def run(*argv):
        return subprocess.run([str(venv / "bin" / "selfimpact"), *argv], cwd=user, env=env, capture_output=True,
                              text=True)

    where = subprocess.run([str(python), "-c", "import selfimpact; print(selfimpact.__file__)"], cwd=user, env=env,
                           check=True, capture_output=True, text=True).stdout.strip()
    assert Path(where).parent == installed          # not the work tree
    before = _tree(purelib)

    gen = run("generate", "leg.toml")
    assert gen.returncode == 0, gen.stderr
    assert gen.stdout.startswith(f"leg: wrote generated{os.sep}leg{os.sep} in ")
    assert (user / "generated" / "leg" / "leg_casadi.py").is_file()
    check = run("generate", "--check")                # the shipped scenes, in the installed package
    assert check.returncode == 0, check.stdout + check.stderr
    shipped = sorted(p.stem for p in (Path(__file__).resolve().parents[2] / "scenes").glob("*.toml"))
    assert f"up to date for {len(shipped)} scene(s): {', '.join(shipped)}" in check.stdout

    sim = run("simulate", "leg.toml", "--set", "chi=0.6", "--t-end", "0.5", "--out", "run.npz")
    assert sim.returncode == 0, sim.stderr
    assert "chi = 0.6" in sim.stdout and (user / "run.npz").is_file() and (user / "run.json").is_file()
    cache = home / ".cache" / "selfimpact" / "scenes"
    keys = [p for p in cache.iterdir()]
    assert len(keys) == 1 and (keys[0] / "leg" / "leg_casadi.py").is_file()
    assert oct(cache.stat().st_mode & 0o777) == "0o700" and oct(keys[0].stat().st_mode & 0o777) == "0o700"

    rest = run("restitution", "--scene", "leg.toml")
    assert rest.returncode == 0, rest.stderr
    assert "k, chi" in rest.stdout and "chi = 0.7" in rest.stdout and "k   = 1e+06" in rest.stdout

    folder = run("simulate", "./generated/leg", "--t-end", "0.1")
    assert folder.returncode == 0, folder.stderr

    assert _tree(purelib) == before                   # nothing written into site-packages
    assert not (installed / "generated" / "leg").exists()
    assert sorted(p.name for p in user.iterdir()) == ["generated", "leg.toml", "run.json", "run.npz"]
