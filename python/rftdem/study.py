"""Studies from Python: the study file's schema, validation and messages, unchanged.

A Study holds the validated C++ study. Every change goes through the same parser as the file
and the command line's --set (rftdem check FILE --set key=value), so a value the command
refuses is refused here with the same message.
"""

import errno
import os
import re
import tomllib

from . import _rftdem
from . import _toml


class StudyError(_rftdem.InputError):
    """A bad study: the message is the command's ("file:line: key 'a.b' = value: why").

    Attributes (None where the message has none): file, line, key, value, reason, and
    assignment (the "key=value" that was set, for a value set from Python or --set). A value
    set from Python is named so ("set from Python: field.cov=-1: ..."), where the command line
    says "--set field.cov=-1: ...".
    """

    _pattern = re.compile(r"^(?P<where>.*?): key '(?P<key>[^']*)'(?: = (?P<value>.*?))?: (?P<reason>.*)$",
                          re.S)

    def __init__(self, message):
        super().__init__(message)
        self.message = message
        self.file = self.line = self.key = self.value = self.reason = self.assignment = None
        m = self._pattern.match(message)
        where = m.group("where") if m else message.split(": ", 1)[0]
        if m:
            self.key, self.value, self.reason = m.group("key"), m.group("value"), m.group("reason")
        for prefix in ("--set ", _FROM_PYTHON):
            if where.startswith(prefix):
                self.assignment = where[len(prefix):]
                return
        file, sep, line = where.rpartition(":")
        if sep and line.isdigit():
            self.file, self.line = file, int(line)
        else:
            self.file = where


_FROM_PYTHON = "set from Python: "


def _core_call(function, *args):
    """Calls the compiled core, turning its study errors into StudyError (a value the caller
    set from Python is named as such, not as the command line's --set)."""
    try:
        return function(*args)
    except _rftdem.StudyError as e:
        message = str(e)
        if message.startswith("--set "):
            message = _FROM_PYTHON + message[len("--set "):]
        raise StudyError(message) from None


def _require_file(path, what):
    if not os.path.exists(path):
        raise FileNotFoundError(errno.ENOENT, f"{what} not found", os.fspath(path))


def _flatten(d, prefix=""):
    """{"field": {"cov": 0.5}} and {"field.cov": 0.5} alike -> [("field.cov", 0.5)]."""
    out = []
    for key, value in d.items():
        path = f"{prefix}{key}"
        if isinstance(value, dict):
            out += _flatten(value, path + ".")
        else:
            out.append((path, value))
    return out


class Study:
    """A validated study. Create it with Study.load(path), Study.from_dict(d) or Study.from_text().

    study["field.cov"] reads a key (defaults filled in), study["field.cov"] = 0.5 sets one,
    study.update({...}) sets several at once (validated together), study.save(path) writes it
    out in full, as `rftdem check` prints it.
    """

    def __init__(self, core, path):
        self._core = core
        self._path = os.fspath(path)  # for relative paths (output, cache) and messages
        self._values = None

    # ---- making one -------------------------------------------------------------------------
    @classmethod
    def load(cls, path, overrides=None):
        """Reads and validates a study file (with its base files); overrides as in --set."""
        path = os.fspath(path)
        _require_file(path, "study file")
        ov = [f"{k}={_toml.literal(v)}" for k, v in _flatten(overrides or {})]
        return cls(_core_call(_rftdem.load_study, path, ov), path)

    @classmethod
    def from_text(cls, text, path="study.toml"):
        """A study from TOML text; `path` names it in messages and anchors its relative paths
        (its base file, its output, a relative cache folder), as if it were a file there."""
        return cls(_core_call(_rftdem.parse_study, text, os.fspath(path), []), path)

    @classmethod
    def from_dict(cls, d, path="study.toml"):
        """A study from a dict of sections ({"field": {"cov": 0.5}}, or flat {"field.cov": 0.5});
        "sweep" is a list of {"key": ..., "values": [...]}. Every other key is set as the
        command line's --set sets it, so messages name the key and value."""
        d = dict(d)
        sweeps = d.pop("sweep", [])
        text = _toml.dumps({"sweep": sweeps})
        ov = [f"{k}={_toml.literal(v)}" for k, v in _flatten(d)]
        return cls(_core_call(_rftdem.parse_study, text, os.fspath(path), ov), path)

    # ---- reading and setting keys -----------------------------------------------------------
    def to_toml(self):
        """The study in full, every default filled in, in schema order (`rftdem check`)."""
        return self._core.to_toml()

    def as_dict(self):
        """The study in full as nested dicts (what to_toml() says)."""
        if self._values is None:
            self._values = tomllib.loads(self.to_toml())
        return self._values

    def __getitem__(self, key):
        tables = self.as_dict()
        if key == "sweep":
            return [dict(s) for s in tables.get("sweep", [])]
        section, _, name = key.partition(".")
        try:
            return tables[section][name]
        except KeyError:
            raise KeyError(f"'{key}' is not a key of the study schema") from None

    def __setitem__(self, key, value):
        self.update({key: value})

    # The mapping protocol over the schema's keys ("section.key"; "sweep" for the sweep list).
    def __contains__(self, key):
        return key == "sweep" or key in _schema_keys()

    def __iter__(self):
        return iter(_schema_keys())

    def __len__(self):
        return len(_schema_keys())

    def get(self, key, default=None):
        """study[key], or `default` for a key the schema does not have."""
        return self[key] if key in self else default

    def items(self):
        """(key, value) for every key of the schema, defaults filled in."""
        return [(k, self[k]) for k in self]

    def update(self, values):
        """Sets several keys at once, validated together (a pair that must change together,
        radius_min_mm and radius_max_mm, say). "sweep" replaces the study's [[sweep]] list."""
        values = dict(values)
        if "sweep" in values:
            tables = {k: v for k, v in self.as_dict().items() if k != "sweep"}
            tables["sweep"] = values.pop("sweep")
            core = _core_call(_rftdem.parse_study, _toml.dumps(tables), self._path, [])
        else:
            core = self._core
        ov = [f"{k}={_toml.literal(v)}" for k, v in _flatten(values)]
        if ov:
            core = _core_call(_rftdem.parse_study, core.to_toml(), self._path, ov)
        self._core, self._values = core, None
        return self

    def copy(self, **changes):
        """A copy; keyword arguments set keys with '__' for '.' (copy(field__cov=0.5))."""
        other = Study(self._core, self._path)
        if changes:
            other.update({k.replace("__", "."): v for k, v in changes.items()})
        return other

    def keys(self):
        """Every key path of the schema (section.key)."""
        return list(_schema_keys())

    def save(self, path):
        """Writes the study in full. Reading the file back gives the same study."""
        with open(path, "w", encoding="utf-8") as f:
            f.write(self.to_toml())

    # ---- what it describes ------------------------------------------------------------------
    @property
    def path(self):
        """The file the study was read from (or stands for)."""
        return self._path

    @property
    def bases(self):
        """The base study files merged in, nearest first."""
        return list(self._core.bases)

    def output_path(self):
        """The results file: study.output resolved against the study file's folder."""
        return self._core.output_path()

    def cells(self):
        """The (sweep point, size) cells, in the results file's sweep_point order."""
        return self._core.cells()

    def sweep_points(self):
        """The points of the sweep grid, with the value each sweep key takes."""
        return self._core.sweep_points()

    # A study pickles (and deep-copies, as OpenTURNS does with a function's state) as its full
    # text and path, and is rebuilt from them by the same parser.
    def __getstate__(self):
        return {"text": self.to_toml(), "path": self._path}

    def __setstate__(self, state):
        self._path = state["path"]
        self._core = _core_call(_rftdem.parse_study, state["text"], self._path, [])
        self._values = None

    def __eq__(self, other):
        return isinstance(other, Study) and self.to_toml() == other.to_toml()

    def __repr__(self):
        name = self.as_dict().get("study", {}).get("name", "")
        return f"<rftdem.Study '{name}' from {self._path}: {len(self.cells())} cell(s)>"


def _schema_keys():
    return list(_rftdem.schema_keys())


def as_study(study):
    """A Study, or a path to a study file read into one."""
    return study if isinstance(study, Study) else Study.load(study)
