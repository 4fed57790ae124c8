"""The zip writer of both runtimes' FMUs and of the SSP: the bytes depend only on the entries."""

import os
import tempfile
import zipfile
from pathlib import Path

ZIP_TIME = (1980, 1, 1, 0, 0, 0)  # earliest time a zip can store


def write_zip(path, entries):
    """Write ``entries`` (name -> bytes) as a zip whose bytes depend only on the entries.

    The zip is written beside ``path`` under a temporary name and renamed onto it, so a process that
    opens ``path`` meanwhile (another command building or running the same FMUs) sees the old file or
    the new one, never half of one.
    """
    path = Path(path)
    handle, partial = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".partial", dir=path.parent)
    try:
        with os.fdopen(handle, "wb") as file, zipfile.ZipFile(file, "w") as archive:
            for name in sorted(entries):
                info = zipfile.ZipInfo(name, date_time=ZIP_TIME)
                info.compress_type = zipfile.ZIP_DEFLATED
                info.create_system = 3  # unix, so the permission bits below are honoured
                executable = name.startswith("binaries/")
                info.external_attr = (0o755 if executable else 0o644) << 16
                archive.writestr(info, entries[name], compresslevel=9)
        os.chmod(partial, 0o644)  # mkstemp's 0o600 is not what a written file has
        os.replace(partial, path)
    except BaseException:
        os.unlink(partial)
        raise
