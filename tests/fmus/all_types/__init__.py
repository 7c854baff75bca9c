"""A foreign FMI 3.0 FMU with every value type (all_types.c, modelDescription.xml): built by `build`."""

from __future__ import annotations

import subprocess
import zipfile
from pathlib import Path

from components.fmi3.build import C_COMPILER, FMI3_HEADERS_DIR

HERE = Path(__file__).parent
SOURCES = ("all_types.c",)


def build(out_dir: Path) -> Path:
    """Compile all_types.c against FMPy's FMI 3.0 headers and zip it with its model description into
    `out_dir`/all_types.fmu (a second)."""
    library = out_dir / "all_types.so"
    subprocess.run([C_COMPILER, "-std=c99", "-O2", "-Wall", "-fPIC", "-shared", "-I", str(FMI3_HEADERS_DIR),
                    str(HERE / "all_types.c"), "-o", str(library)], check=True)
    fmu = out_dir / "all_types.fmu"
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.write(HERE / "modelDescription.xml", "modelDescription.xml")
        archive.write(library, "binaries/x86_64-linux/all_types.so")
        for name in SOURCES:
            archive.write(HERE / name, f"sources/{name}")
    return fmu
