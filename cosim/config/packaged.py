"""TOML files given by path, or by the name of one shipped in a package folder."""

from importlib import resources
from pathlib import Path


def builtin_names(package):
    """Names (without .toml) of the files shipped in ``package``."""
    return sorted(p.name[:-5] for p in resources.files(package).iterdir() if p.name.endswith(".toml"))


def read_toml_text(name_or_path, package, kind, error):
    """(text, name, folder) of a TOML file: a path, or the name of a file in ``package``.

    ``folder`` holds the file (for a shipped file, the package's folder, so that a shipped
    scenario can name a shipped CSV path beside it). ``kind`` names the file in messages ("scenario");
    ``error`` is the exception class raised for a missing or unreadable file.
    """
    path = Path(name_or_path)
    if path.suffix == ".toml" or path.exists():
        try:
            return path.read_text(), path.stem, path.parent
        except OSError as failure:
            raise error(f"cannot read {kind} file {str(path)!r}: {failure.strerror}") from None
    names = builtin_names(package)
    if name_or_path not in names:
        raise error(f"no {kind} {name_or_path!r}: give a .toml file or one of {', '.join(names)}")
    folder = resources.files(package)
    return (folder / f"{name_or_path}.toml").read_text(), name_or_path, Path(str(folder))
