# Copyright 2026 hppf_ros developers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""The one typestore of hppf bags and a builder from the field dicts of ``data.messages``.

``hppf_ros.data.messages`` describes messages as nested dicts of plain fields so that the
same conversion serves rosbags dataclasses (here) and rclpy messages (``fill_message``).
``build`` turns such a dict into a rosbags dataclass using the typestore's field table, so
no message layout is written down twice.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.store import Typestore

#: Kilted: the distro whose pip wheels the package runs on (identical RIHS01 type hashes).
TYPESTORE: Typestore = get_typestore(Stores.ROS2_KILTED)

_NAME, _ARRAY, _SEQUENCE = 2, 3, 4  # rosbags Nodetype values
_NUMPY_DTYPES = {
    "bool": np.bool_, "byte": np.uint8, "char": np.uint8,
    "int8": np.int8, "uint8": np.uint8, "int16": np.int16, "uint16": np.uint16,
    "int32": np.int32, "uint32": np.uint32, "int64": np.int64, "uint64": np.uint64,
    "float32": np.float32, "float64": np.float64,
}


def build(typename: str, fields: Mapping[str, Any]) -> Any:
    """A rosbags message of ``typename`` from a nested field dict.

    Sub-messages are dicts (or ready messages), sequences of sub-messages lists of either;
    numeric arrays become numpy arrays of the field's dtype. A missing or unknown field is a
    ``KeyError`` naming the type and field.
    """
    try:
        _consts, defs = TYPESTORE.fielddefs[typename]
    except KeyError:
        raise KeyError(f"unknown message type {typename!r}") from None
    names = {name for name, _ in defs}
    unknown = set(fields) - names
    if unknown:
        raise KeyError(f"{typename}: unknown field(s) {sorted(unknown)}")
    kwargs = {}
    for name, (nodetype, desc) in defs:
        if name not in fields:
            raise KeyError(f"{typename}: field {name!r} missing")
        kwargs[name] = _value(nodetype, desc, fields[name])
    return TYPESTORE.types[typename](**kwargs)


def _value(nodetype: int, desc: Any, value: Any) -> Any:
    if nodetype == _NAME:
        return build(desc, value) if isinstance(value, Mapping) else value
    if nodetype in (_ARRAY, _SEQUENCE):
        (elem_type, elem_desc), _size = desc
        if elem_type == _NAME:
            return [build(elem_desc, v) if isinstance(v, Mapping) else v for v in value]
        dtype = _NUMPY_DTYPES.get(elem_desc[0])
        return list(value) if dtype is None else np.asarray(value, dtype=dtype).reshape(-1)
    return value


def serialize(msg: Any) -> bytes:
    """CDR bytes of a rosbags message."""
    return bytes(TYPESTORE.serialize_cdr(msg, msg.__msgtype__))


def deserialize(raw: bytes | memoryview, typename: str) -> Any:
    """A rosbags message from CDR bytes."""
    return TYPESTORE.deserialize_cdr(raw, typename)
