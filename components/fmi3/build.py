"""Compile a component into an FMI 3.0 Co-Simulation FMU, cached by a hash of everything that goes in."""

from __future__ import annotations

import functools
import hashlib
import os
import shutil
import subprocess
import tempfile
import uuid
import xml.etree.ElementTree as ET
import zipfile
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import fmpy

from components.errors import BuildError, ImporterError
from components.fmi3.importer import read_description
from components.fmi3.model_description import DefaultExperiment, model_description_xml, variables_header
from components.fmi3.variables import Variable, number_variables, scalar_elements

SHELL_DIR = Path(__file__).parent / "c"
FMI3_HEADERS_DIR = Path(fmpy.__file__).parent / "c-code"
PLATFORM = "x86_64-linux"
#: Bumped when the packaging itself changes, so old cached FMUs are rebuilt.
PACKAGING_VERSION = "3"
#: Flags for the C sources (the shell, generated C); `compiler`/`compile_flags` are the model's.
C_COMPILER = "gcc"
C_FLAGS: tuple[str, ...] = ("-O3", "-std=c99", "-fPIC", "-Wall")


def repository_root() -> Path:
    """The project folder (parent of components/)."""
    return Path(__file__).resolve().parents[2]


def fmu_directory() -> Path:
    """Where built FMUs go: $HEXAPOD_FMU_DIR (made absolute; empty counts as unset) or <repository>/fmus."""
    return Path(os.environ.get("HEXAPOD_FMU_DIR") or repository_root() / "fmus").absolute()


@dataclass(frozen=True)
class ModelSpec:
    """Everything needed to build one component's FMU.

    `generate` returns files written next to the sources before compiling (e.g. CasADi C code);
    its output takes part in the hash, so a change in the equations rebuilds the FMU.
    """

    identifier: str
    description: str
    variables: tuple[Variable, ...]
    sources: tuple[Path, ...]
    generate: Callable[[], Mapping[str, str]] = field(default=lambda: {})
    resources: Mapping[str, Path] = field(default_factory=dict)
    experiment: DefaultExperiment = DefaultExperiment()
    fixed_internal_step_s: float | None = None
    compiler: str = "gcc"
    compile_flags: tuple[str, ...] = C_FLAGS
    link_flags: tuple[str, ...] = ("-lm",)
    #: Shared libraries shipped next to the binary (found through rpath $ORIGIN).
    bundled_libraries: tuple[Path, ...] = ()
    #: Expose arrays as scalars `name[i]` (for importers without FMI 3.0 arrays); same C code.
    scalar_interface: bool = False
    #: Libraries a rebuild needs beyond the shipped sources: (name, description), written into
    #: sources/buildDescription.xml as external libraries (e.g. header-only Pinocchio).
    external_libraries: tuple[tuple[str, str], ...] = ()

    def numbered_variables(self) -> tuple[Variable, ...]:
        """The FMU's interface variables with their value references."""
        return number_variables(scalar_elements(self.variables) if self.scalar_interface else self.variables)


@dataclass(frozen=True)
class BuildResult:
    path: Path
    token: str
    rebuilt: bool


@functools.cache
def compiler_version(compiler: str) -> str:
    """`compiler --version`'s output (cached), or BuildError."""
    try:
        return subprocess.run([compiler, "--version"], capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError) as error:
        raise BuildError("?", "compiler check", f"'{compiler}' is not usable: {error}") from error


def _inputs(spec: ModelSpec) -> tuple[dict[str, str], dict[str, bytes]]:
    """Generated text files and the bytes of every source that goes into the build."""
    generated = dict(spec.generate())
    files: dict[str, bytes] = {}
    for path in (SHELL_DIR / "fmi3_shell.c", SHELL_DIR / "fmi3_shell.h", *spec.sources):
        files[path.name] = path.read_bytes()
    for name, path in sorted(spec.resources.items()):
        files[f"resources/{name}"] = path.read_bytes()
    for path in spec.bundled_libraries:
        files[f"binaries/{path.name}"] = path.read_bytes()
    return generated, files


def build_token(spec: ModelSpec, generated: Mapping[str, str], files: Mapping[str, bytes]) -> str:
    """instantiationToken: a UUID derived from the hash of every build input."""
    digest = hashlib.sha256()
    for part in (PACKAGING_VERSION, spec.identifier, spec.description, repr(spec.numbered_variables()),
                 repr(spec.experiment), repr(spec.fixed_internal_step_s), spec.compiler,
                 compiler_version(spec.compiler), compiler_version(C_COMPILER), repr(C_FLAGS),
                 repr(spec.compile_flags), repr(spec.link_flags), repr(spec.scalar_interface)):
        digest.update(part.encode())
    for name in sorted(generated):
        digest.update(name.encode() + generated[name].encode())
    for name in sorted(files):
        digest.update(name.encode() + files[name])
    return "{" + str(uuid.UUID(bytes=digest.digest()[:16])) + "}"


def source_digest(spec: ModelSpec) -> str:
    """sha256 of what an FMU computes from: its generated and hand-written sources and its variables; unlike the
    token, free of paths and compiler versions (the same on every machine that builds the same sources)."""
    generated, files = _inputs(spec)
    digest = hashlib.sha256(repr(spec.numbered_variables()).encode())
    for name in sorted(generated):
        digest.update(name.encode() + generated[name].encode())
    for name in sorted(files):
        digest.update(Path(name).name.encode() + files[name])
    return digest.hexdigest()


def cached_token(fmu_path: Path) -> str | None:
    """The instantiationToken of an existing FMU, or None if there is no readable one."""
    if not fmu_path.is_file():
        return None
    try:
        return read_description(fmu_path).instantiationToken
    except ImporterError:  # an unreadable file means "rebuild"
        return None


def build_fmu(spec: ModelSpec, force: bool = False, out_dir: Path | None = None,
              progress: Callable[[str], None] | None = None) -> BuildResult:
    """Build `<out_dir>/<identifier>.fmu` unless an FMU with the same token is already there. Processes that
    build the same FMU at once (parallel runs whose sources changed) take turns: the first builds, the others
    find its FMU."""
    from filelock import FileLock

    out_dir = out_dir or fmu_directory()
    fmu_path = out_dir / f"{spec.identifier}.fmu"
    generated, files = _inputs(spec)
    token = build_token(spec, generated, files)
    if not force and cached_token(fmu_path) == token:
        return BuildResult(fmu_path, token, rebuilt=False)
    out_dir.mkdir(parents=True, exist_ok=True)
    with FileLock(out_dir / f".{spec.identifier}.fmu.lock"):
        if not force and cached_token(fmu_path) == token:          # another process built it meanwhile
            return BuildResult(fmu_path, token, rebuilt=False)
        return _build(spec, generated, token, fmu_path, progress)


def _build(spec: ModelSpec, generated: Mapping[str, str], token: str, fmu_path: Path,
           progress: Callable[[str], None] | None) -> BuildResult:
    if progress:
        progress(f"building {fmu_path.name}")
    variables = spec.numbered_variables()
    with tempfile.TemporaryDirectory(prefix=f"fmu-{spec.identifier}-") as tmp:
        work = Path(tmp)
        for name, text in generated.items():
            (work / name).write_text(text)
        (work / "model_variables.h").write_text(variables_header(spec.identifier, token, spec.variables, variables))
        library = work / f"{spec.identifier}.so"
        _compile(spec, work, library)
        description = model_description_xml(spec.identifier, spec.description, token, variables,
                                            spec.experiment, spec.fixed_internal_step_s)
        source_names = [p.name for p in _source_files(spec, work)]
        partial = fmu_path.with_suffix(f".fmu.{os.getpid()}.partial")
        try:
            with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as archive:
                archive.writestr("modelDescription.xml", description)
                archive.write(library, f"binaries/{PLATFORM}/{spec.identifier}.so")
                for shared in spec.bundled_libraries:
                    archive.write(shared, f"binaries/{PLATFORM}/{shared.name}")
                for name, path in spec.resources.items():
                    archive.write(path, f"resources/{name}")
                for name in sorted(generated):
                    archive.write(work / name, f"sources/{name}")
                for source in (SHELL_DIR / "fmi3_shell.c", SHELL_DIR / "fmi3_shell.h", *spec.sources):
                    archive.write(source, f"sources/{source.name}")
                archive.write(work / "model_variables.h", "sources/model_variables.h")
                archive.writestr("sources/buildDescription.xml", build_description_xml(spec, source_names))
            os.replace(partial, fmu_path)
        finally:
            partial.unlink(missing_ok=True)      # a failed packaging leaves nothing behind
    return BuildResult(fmu_path, token, rebuilt=True)


def _language(flags: tuple[str, ...], default: str) -> str:
    """FMI's language name from a -std= flag: -std=c99 -> C99, -std=c++17 -> C++17."""
    standard = next((f.split("=", 1)[1] for f in flags if f.startswith("-std=")), default)
    return standard.upper().replace("GNU", "C")


def build_description_xml(spec: ModelSpec, source_names: list[str]) -> str:
    """sources/buildDescription.xml (FMI 3.0): what an importer needs to rebuild the binary from sources/.

    One source file set: importers such as FMPy's build_platform_binary read the first only, and a
    C++ set compiles the C files as C."""
    cpp = spec.compiler != C_COMPILER
    flags = spec.compile_flags if cpp else C_FLAGS
    root = ET.Element("fmiBuildDescription", {"fmiVersion": "3.0"})
    configuration = ET.SubElement(root, "BuildConfiguration", {
        "modelIdentifier": spec.identifier, "platform": PLATFORM,
        "description": f"{spec.description}; built by hexapod-cosim with {spec.compiler}"})
    sources = ET.SubElement(configuration, "SourceFileSet", {
        "language": _language(flags, "c++17" if cpp else "c99"), "compiler": spec.compiler,
        "compilerOptions": " ".join(f for f in flags if not f.startswith(("-I", "-isystem")) and "/" not in f)})
    for name in source_names:
        ET.SubElement(sources, "SourceFile", {"name": name})
    for flag in flags:
        if flag.startswith("-D"):
            name, _, value = flag[2:].partition("=")
            ET.SubElement(sources, "PreprocessorDefinition", {"name": name, **({"value": value} if value else {})})
    ET.SubElement(sources, "IncludeDirectory", {"name": "."})
    for flag in spec.link_flags:
        if flag.startswith("-l"):
            ET.SubElement(configuration, "Library", {"name": flag[2:], "external": "true",
                                                     "description": "system library"})
    for shared in spec.bundled_libraries:
        ET.SubElement(configuration, "Library", {"name": shared.name, "external": "false",
                                                 "description": f"shipped in binaries/{PLATFORM}/ (rpath $ORIGIN)"})
    for name, text in spec.external_libraries:
        ET.SubElement(configuration, "Library", {"name": name, "external": "true", "description": text})
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def _source_files(spec: ModelSpec, work: Path) -> list[Path]:
    """Every file that is compiled, in build order: the shell, the model's sources, generated sources."""
    generated = [work / n for n in sorted(os.listdir(work)) if n.endswith((".c", ".cpp"))]
    return [s for s in (SHELL_DIR / "fmi3_shell.c", *spec.sources, *generated) if s.suffix in (".c", ".cpp", ".cc")]


def _run(spec: ModelSpec, command: list[str]) -> None:
    if shutil.which(command[0]) is None:
        raise BuildError(spec.identifier, "compile", f"compiler '{command[0]}' not found on PATH")
    result = subprocess.run(command, capture_output=True, text=True)
    if result.returncode != 0:
        raise BuildError(spec.identifier, "compile", f"{' '.join(command)}\n{result.stderr[-4000:]}")


def _compile(spec: ModelSpec, work: Path, library: Path) -> None:
    """C sources with gcc, the model's sources with its compiler, linked by the model's compiler."""
    source_dirs = sorted({str(p.parent) for p in spec.sources})
    includes = ["-I", str(work), "-I", str(SHELL_DIR), "-I", str(FMI3_HEADERS_DIR)]
    for directory in source_dirs:
        includes += ["-I", directory]
    objects = []
    for source in _source_files(spec, work):
        obj = work / f"{source.stem}{source.suffix.replace('.', '_')}.o"
        compiler, flags = (C_COMPILER, C_FLAGS) if source.suffix == ".c" else (spec.compiler, spec.compile_flags)
        _run(spec, [compiler, *flags, "-fvisibility=default", *includes, "-c", str(source), "-o", str(obj)])
        objects.append(str(obj))
    bundled = []
    for shared in spec.bundled_libraries:
        bundled += ["-L", str(shared.parent), f"-l:{shared.name}"]
    rpath = ["-Wl,-rpath,$ORIGIN"] if spec.bundled_libraries else []
    _run(spec, [spec.compiler, "-shared", *objects, "-o", str(library), "-Wl,--no-undefined", *rpath, *bundled,
                *spec.link_flags])
