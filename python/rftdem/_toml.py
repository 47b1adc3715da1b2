"""TOML text for Python values: the literals of key assignments and whole study tables.

Only what study files use: booleans, integers, reals, strings, lists of them, tables of them
and the array of tables [[sweep]].
"""

import json
import math
import numbers


def literal(value):
    """The TOML literal of a value: 0.5, 3, true, "text", [1.0, 1.5]."""
    if isinstance(value, bool) or type(value).__name__ == "bool_":
        return "true" if value else "false"
    if isinstance(value, numbers.Integral):
        return str(int(value))
    if isinstance(value, numbers.Real):
        x = float(value)
        if math.isnan(x):
            return "nan"
        if math.isinf(x):
            return "inf" if x > 0 else "-inf"
        # repr is the shortest text that reads back to the same double
        text = repr(x)
        return text if any(c in text for c in ".en") else text + ".0"
    if isinstance(value, str):
        # A JSON string is a TOML basic string (same escapes, \uXXXX included).
        return json.dumps(value, ensure_ascii=False)
    if isinstance(value, (list, tuple)) or hasattr(value, "tolist"):
        items = value.tolist() if hasattr(value, "tolist") else value
        if not isinstance(items, list):  # a NumPy scalar
            return literal(items)
        return "[" + ", ".join(literal(v) for v in items) + "]"
    raise TypeError(f"{type(value).__name__} has no TOML form (use a number, string, bool or list)")


def dumps(tables):
    """A study document: {"section": {"key": value}}, and "sweep": [{"key": ..., "values": ...}]."""
    lines = []
    for section, body in tables.items():
        if section == "sweep":
            continue
        if not isinstance(body, dict):
            raise TypeError(f"'{section}' must be a table of keys (a dict), not {type(body).__name__}")
        lines.append(f"[{section}]")
        lines += [f"{key} = {literal(v)}" for key, v in body.items()]
        lines.append("")
    for sweep in tables.get("sweep", []):
        lines.append("[[sweep]]")
        lines += [f"{key} = {literal(v)}" for key, v in sweep.items()]
        lines.append("")
    return "\n".join(lines)
