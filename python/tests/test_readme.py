"""The README's Python examples run as written: every `/usr/bin/python3 - <<'PY'` block of
README.md, in a scratch folder laid out like the repository's (its tests/app/studies), with the
package the build made."""

import os
import re
import shutil
import subprocess
import sys

from conftest import SOURCE, TINY

BLOCK = re.compile(r"/usr/bin/python3 - <<'PY'\n(.*?)\nPY\n", re.S)


def test_every_python_example_of_the_readme_runs(tmp_path):
    blocks = BLOCK.findall((SOURCE / "README.md").read_text())
    assert blocks, "README.md has no Python example"
    studies = tmp_path / "tests" / "app" / "studies"
    studies.mkdir(parents=True)
    shutil.copy(TINY, studies / "tiny.toml")
    shutil.copytree(TINY.parent / "cache", studies / "cache")
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in sys.path if p)  # this test's rftdem package
    for code in blocks:
        p = subprocess.run([sys.executable, "-"], input=code, text=True, capture_output=True,
                           cwd=tmp_path, env=env, timeout=600)
        assert p.returncode == 0, f"README example failed:\n{code}\n{p.stderr[-2000:]}"
