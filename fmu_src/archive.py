"""The zip writer of both runtimes' FMUs and of the SSP: the bytes depend only on the entries."""

import zipfile

ZIP_TIME = (1980, 1, 1, 0, 0, 0)  # earliest time a zip can store


def write_zip(path, entries):
    """Write ``entries`` (name -> bytes) as a zip whose bytes depend only on the entries."""
    with zipfile.ZipFile(path, "w") as archive:
        for name in sorted(entries):
            info = zipfile.ZipInfo(name, date_time=ZIP_TIME)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.create_system = 3  # unix, so the permission bits below are honoured
            executable = name.startswith("binaries/")
            info.external_attr = (0o755 if executable else 0o644) << 16
            archive.writestr(info, entries[name], compresslevel=9)
