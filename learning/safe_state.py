"""Training state as data only: nested containers encoded to one JSON document plus named tensors, for a
safetensors file. Reading it back runs no code of the file's choosing (no pickle): the JSON is parsed, the
tensors are raw numbers, and the only objects built are the containers below and the dataclasses of
ALLOWED_DATACLASSES, by their field names.

Encoding (a JSON value, or an object with one "$" tag):
- None, bool, int (any size), float (NaN and infinities as JSON's extensions), str: themselves;
- list: a list; dict with str keys that do not start with "$": an object; any other dict: {"$dict": [[k, v], ...]};
- tuple: {"$tuple": [...]}; bytes: {"$bytes": name}, a uint8 tensor;
- numpy array: {"$array": name}; numpy scalar: {"$scalar": dtype, "value": v}; torch tensor: {"$tensor": name};
- an allowed dataclass: {"$dataclass": class name, "fields": {...}}.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import torch

TAGS = ("$dict", "$tuple", "$bytes", "$array", "$scalar", "$tensor", "$dataclass")


class UnsafeStateError(ValueError):
    """The document holds something this format does not build (an unknown tag or class, a missing tensor)."""


def allowed_dataclasses() -> dict[str, type]:
    """The only classes a document may name: the learner's and the env's state records."""
    from learning.config import ActionSpec, DdpgConfig, LearningConfig, ResetConfig, RewardConfig, SafetyConfig
    from learning.env import EpisodeTotals
    from learning.features import Reading

    classes = (Reading, EpisodeTotals, LearningConfig, ActionSpec, RewardConfig, SafetyConfig, ResetConfig,
               DdpgConfig)
    return {cls.__name__: cls for cls in classes}


def encode(value: object) -> tuple[Any, dict[str, torch.Tensor]]:
    """`value` as (JSON-able document, tensors by name); TypeError naming the path of anything else."""
    tensors: dict[str, torch.Tensor] = {}
    allowed = allowed_dataclasses()

    def store(tensor: torch.Tensor) -> str:
        name = str(len(tensors))
        tensors[name] = tensor.detach().contiguous().clone()      # safetensors keeps no shared storage
        return name

    def walk(item: object, path: str) -> Any:  # noqa: ANN401 - a JSON value
        if item is None or isinstance(item, bool | int | float | str) and not isinstance(item, np.generic):
            return item
        if isinstance(item, np.generic):
            return {"$scalar": item.dtype.str, "value": item.item()}
        if isinstance(item, np.ndarray):
            if item.dtype == object:
                raise TypeError(f"{path}: an object array cannot be stored as data")
            return {"$array": store(torch.from_numpy(item.copy(order="C")))}      # (keeps a 0-d array 0-d)
        if isinstance(item, torch.Tensor):
            return {"$tensor": store(item)}
        if isinstance(item, bytes | bytearray):
            return {"$bytes": store(torch.frombuffer(bytearray(item), dtype=torch.uint8) if item else
                                    torch.zeros(0, dtype=torch.uint8))}
        if isinstance(item, tuple):
            return {"$tuple": [walk(x, f"{path}[{i}]") for i, x in enumerate(item)]}
        if isinstance(item, list):
            return [walk(x, f"{path}[{i}]") for i, x in enumerate(item)]
        if isinstance(item, dict):
            if all(isinstance(k, str) and not k.startswith("$") for k in item):
                return {k: walk(v, f"{path}.{k}") for k, v in item.items()}
            return {"$dict": [[walk(k, f"{path} key"), walk(v, f"{path}[{k!r}]")] for k, v in item.items()]}
        if dataclasses.is_dataclass(item) and allowed.get(type(item).__name__) is type(item):
            return {"$dataclass": type(item).__name__,
                    "fields": {f.name: walk(getattr(item, f.name), f"{path}.{f.name}")
                               for f in dataclasses.fields(item) if f.init}}
        raise TypeError(f"{path}: a {type(item).__name__} cannot be stored as data")

    return walk(value, "state"), tensors


def decode(document: Any, tensor: Any) -> object:  # noqa: ANN401 - a JSON value in, any state out
    """The value `encode` made; `tensor(name)` returns a stored tensor. UnsafeStateError for anything else."""
    allowed = allowed_dataclasses()
    used: set[str] = set()

    def fetch(name: object) -> torch.Tensor:
        if not isinstance(name, str):
            raise UnsafeStateError(f"a tensor reference {name!r} is not a name")
        if name in used:                # each stored tensor once: a name repeated would multiply the memory
            raise UnsafeStateError(f"the tensor '{name}' is referenced twice")
        used.add(name)
        try:
            return tensor(name)
        except Exception:  # noqa: BLE001 - safetensors raises its own kinds for a missing name
            raise UnsafeStateError(f"no stored tensor '{name}'") from None

    def walk(item: Any) -> object:  # noqa: ANN401
        if item is None or isinstance(item, bool | int | float | str):
            return item
        if isinstance(item, list):
            return [walk(x) for x in item]
        if not isinstance(item, dict):
            raise UnsafeStateError(f"a {type(item).__name__} in the document")
        tags = [k for k in item if k.startswith("$")]
        if not tags:
            return {k: walk(v) for k, v in item.items()}
        tag = tags[0]
        if tag not in TAGS:
            raise UnsafeStateError(f"unknown tag {tag}")
        body = item[tag]
        if tag == "$tuple":
            return tuple(walk(x) for x in _list(body, tag))
        if tag == "$dict":
            return {_hashable(walk(pair[0])): walk(pair[1]) for pair in _pairs(body)}
        if tag == "$tensor":
            return fetch(body)
        if tag == "$array":
            return fetch(body).numpy().copy()
        if tag == "$bytes":
            raw = fetch(body)
            if raw.dtype != torch.uint8 or raw.dim() != 1:
                raise UnsafeStateError("$bytes names a tensor that is not 1-D uint8")
            return raw.numpy().tobytes()
        if tag == "$scalar":
            return _scalar(body, item.get("value"))
        cls = allowed.get(body) if isinstance(body, str) else None
        if cls is None:
            raise UnsafeStateError(f"the class {body!r} is not one a checkpoint may hold")
        fields = item.get("fields")
        names = {f.name for f in dataclasses.fields(cls) if f.init}
        if not isinstance(fields, dict) or set(fields) != names:
            raise UnsafeStateError(f"{body} needs exactly the fields {', '.join(sorted(names))}")
        return cls(**{k: walk(v) for k, v in fields.items()})

    return walk(document)


def _scalar(dtype: object, value: object) -> np.generic:
    """A numpy number: bool, integer or float dtypes only (no object, bytes or void: those build other things)."""
    try:
        kind = np.dtype(dtype).kind if isinstance(dtype, str) else None
        if kind not in ("b", "i", "u", "f") or not isinstance(value, bool | int | float):
            raise UnsafeStateError(f"a scalar of dtype {dtype!r}: only numbers are stored")
        return np.dtype(dtype).type(value)
    except (TypeError, ValueError, OverflowError) as error:
        raise UnsafeStateError(f"a bad scalar ({error})") from None


def _list(body: object, tag: str) -> list:
    if not isinstance(body, list):
        raise UnsafeStateError(f"{tag} holds a {type(body).__name__}, not a list")
    return body


def _pairs(body: object) -> list:
    pairs = _list(body, "$dict")
    if not all(isinstance(p, list) and len(p) == 2 for p in pairs):
        raise UnsafeStateError("$dict holds something other than [key, value] pairs")
    return pairs


def _hashable(key: object) -> object:
    try:
        hash(key)
    except TypeError:
        raise UnsafeStateError(f"a dict key {key!r} that cannot be a key") from None
    return key
