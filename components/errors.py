"""The project's exceptions: one base, specific subclasses that format their own messages.

This module imports nothing of the project's, so every layer (the FMI plumbing, the components,
the co-simulation, the learning code, the command line) can raise and catch the same types.
"""

from __future__ import annotations

from typing import Any


class HexapodError(Exception):
    """Base of every error this project raises on purpose.

    Picklable with its constructor's arguments (a subclass formats its message from several), so an error
    raised in a worker process or a Ray task reaches the caller as itself, notes and attributes included."""

    def __new__(cls, *args: Any, **kwargs: Any) -> HexapodError:  # noqa: ANN401
        error = super().__new__(cls, *args)
        error._constructor = (args, kwargs)
        return error

    def __reduce__(self) -> tuple:
        args, kwargs = getattr(self, "_constructor", (self.args, {}))
        state = {k: v for k, v in self.__dict__.items() if k != "_constructor"}
        return _rebuild, (type(self), args, kwargs, state)


def _rebuild(cls: type[HexapodError], args: tuple, kwargs: dict, state: dict) -> HexapodError:
    error = cls(*args, **kwargs)
    error.__dict__.update(state)
    return error


class BuildError(HexapodError):
    """An FMU could not be generated, compiled or packaged."""

    def __init__(self, component: str, stage: str, detail: str) -> None:
        super().__init__(f"building '{component}' failed at {stage}: {detail}")
        self.component = component
        self.stage = stage
        self.detail = detail


class ImporterError(HexapodError):
    """The FMI importer cannot work with this FMU or this fmpy (a missing symbol, an unsupported version)."""


class FmuCallError(HexapodError):
    """An FMI function returned Discard, Error or Fatal."""

    STATUS_NAMES = ("OK", "Warning", "Discard", "Error", "Fatal")

    def __init__(self, instance: str, function: str, status: int, time_s: float | None,
                 messages: list[str]) -> None:
        status_name = self.STATUS_NAMES[status] if 0 <= status < 5 else f"status {status}"
        where = f" at t = {time_s:.6g} s" if time_s is not None else ""
        detail = ("; FMU said: " + " | ".join(messages[-3:])) if messages else ""
        super().__init__(f"{instance}: {function} returned {status_name}{where}{detail}")
        self.instance = instance
        self.function = function
        self.status = status
        self.time_s = time_s
        self.messages = messages
        self.variable: str | None = None    #: the variable being set, when a setter refused it


class UnknownVariableError(HexapodError):
    """A variable name that the FMU does not declare."""

    def __init__(self, instance: str, name: str, known: list[str]) -> None:
        super().__init__(f"{instance} has no variable '{name}'; it has: {', '.join(sorted(known))}")
        self.instance = instance
        self.name = name


class PresetError(HexapodError):
    """A preset of a component that cannot use the value it was given (resolve adds the file and key path)."""

    def __init__(self, key_suffix: str, message: str) -> None:
        super().__init__(f"{key_suffix}: {message}" if key_suffix else message)
        self.key_suffix = key_suffix      #: e.g. "[1].length" below the preset's own key
        self.message = message


class ScenarioError(HexapodError):
    """A scenario file that cannot be used: names the file, the key path and what was expected."""

    def __init__(self, path: str, key_path: str, message: str) -> None:
        where = f"{path}: {key_path}" if key_path else path
        super().__init__(f"{where}: {message}")
        self.path = path
        self.key_path = key_path
        self.message = message


class MasterError(HexapodError):
    """The master cannot go on: names the component, the time and the cause."""

    def __init__(self, component: str, time_s: float, cause: str) -> None:
        super().__init__(f"{component} at t = {time_s:.6g} s: {cause}")
        self.component = component
        self.time_s = time_s
        self.cause = cause


class InstabilityError(MasterError):
    """A simulation left its valid region: an FMU still discards its step after every allowed halving."""


class LogError(HexapodError):
    """A log file that cannot be written or read back."""


class LogExistsError(LogError):
    """The log's file name is taken (logs are never overwritten): a default name tries the next one."""


class CheckpointError(HexapodError):
    """A training checkpoint that cannot be read, or that is not one of ours: names the file and why."""

    def __init__(self, path: str, message: str) -> None:
        super().__init__(f"{path}: {message}")
        self.path = path
        self.message = message
