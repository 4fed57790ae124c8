"""Another version of this repository's code, importable as ``wmr_ismc`` beside the installed one.

For the benchmarks that measure two versions in one run (bench_versions.py, bench_analyze.py): the
other version runs in fresh processes whose PYTHONPATH starts with :func:`importable`'s folder.
"""

import subprocess
import tarfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("controller", "plant", "cosim", "fmu_src")


def from_git(rev, folder):
    """(source tree, short commit) of the git revision ``rev`` of this repository, unpacked into ``folder``."""
    commit = subprocess.run(["git", "rev-parse", "--short", rev], cwd=ROOT, capture_output=True, text=True,
                            check=True).stdout.strip()
    tree = Path(folder) / "source"
    tree.mkdir(parents=True)
    archive = Path(folder) / "source.tar"
    subprocess.run(["git", "archive", "-o", str(archive), commit], cwd=ROOT, check=True)
    with tarfile.open(archive) as tar:
        tar.extractall(tree, filter="data")
    archive.unlink()
    return tree, commit


def importable(tree, folder):
    """A folder whose wmr_ismc/ links to the packages of the source tree ``tree``: first on PYTHONPATH, a
    process imports that tree (its modules resolve to the tree's own files)."""
    package = Path(folder) / "wmr_ismc"
    package.mkdir(parents=True)
    for name in PACKAGES:
        if not (Path(tree) / name).is_dir():
            raise SystemExit(f"{tree} has no {name}/: pass the top of a source tree of this repository")
        (package / name).symlink_to(Path(tree).resolve() / name)
    return str(folder)
