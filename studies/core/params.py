"""A campaign's parameters, described once (the campaign contract, docs/study_layer.md).

Each campaign's command line (studies/<campaign>/cli.py) holds one tuple of `Param`; from it
come the argparse parser (`add_to_parser`), the columns a yade-batch table may give with
their defaults (`table_defaults`, the campaign's TABLE_DEFAULTS), a table row as the
script's options (`row_argv`, its table_argv) and the keywords its configuration function
takes (`config_kwargs`). The values' ranges are checked there, in the campaign's config,
whose one-line messages name the parameter and the allowed range.

A table row gives a column's value as yade-batch evaluates it (a Python literal). An
option that is not `always` in a row is left out when the column holds its "not given"
value: 0 or '' (or, for a column whose table default is negative, any negative number:
-1 = "the campaign's own"), so the script's own default applies.
"""
from __future__ import annotations

import argparse
import dataclasses
from typing import Any, Dict, List, Optional, Sequence, Tuple

_UNSET = object()


@dataclasses.dataclass(frozen=True)
class Param:
    name: str                                  # the attribute on the parsed args (argparse dest)
    type: Any = str                            # str, int, float, or bool (a flag: --x sets True)
    default: Any = None                        # the parser's default
    help: Optional[str] = None
    flags: Tuple[str, ...] = ()                # option spellings; () -> ("--" + name with '-' for '_')
    choices: Optional[Tuple[Any, ...]] = None
    nargs: Optional[str] = None
    metavar: Optional[str] = None
    # switch: one flag per choice (--quick, --reference) storing it into `name`, mutually
    # exclusive; choice_help is their help, in the order of choices
    switch: bool = False
    choice_help: Tuple[str, ...] = ()
    group: Optional[str] = None                # params sharing a group are mutually exclusive
    column: Optional[str] = None               # the yade-batch column (None: name); table=False: none
    table: bool = True
    table_default: Any = _UNSET                # the column's default; unset: derived (below)
    always: bool = False                       # a row always gives the option (else only when set)
    config: Optional[str] = None               # the config function's keyword taking the value as is

    def __post_init__(self):
        if self.switch and not (self.choices and len(self.choice_help) in (0, len(self.choices))):
            raise ValueError(f"Param {self.name}: a switch needs its choices (and one help per choice)")
        if self.switch and self.type is not str:
            raise ValueError(f"Param {self.name}: a switch stores its choice, a str")

    @property
    def option(self) -> str:
        return self.flags[0] if self.flags else "--" + self.name.replace("_", "-")

    @property
    def column_name(self) -> str:
        return self.column or self.name

    @property
    def column_default(self):
        """The table column's default: as given, else the parser's default for an option a row
        always gives (nargs: its first value), else the type's "not given" value (0, 0.0, '')."""
        if self.table_default is not _UNSET:
            return self.table_default
        if self.always:
            d = self.default
            return d[0] if isinstance(d, (list, tuple)) else d
        return {bool: 0, int: 0, float: 0.0}.get(self.type, "")


def add_to_parser(ap: argparse.ArgumentParser, params: Sequence[Param]) -> argparse.ArgumentParser:
    """The options of params, added to ap in their order (help lists them so)."""
    groups: Dict[str, Any] = {}

    def target(p):
        if p.group is None:
            return ap
        if p.group not in groups:
            groups[p.group] = ap.add_mutually_exclusive_group()
        return groups[p.group]

    for p in params:
        if p.switch:
            g = ap.add_mutually_exclusive_group()
            helps = p.choice_help or (None,) * len(p.choices)
            for choice, h in zip(p.choices, helps):
                g.add_argument("--" + choice, dest=p.name, action="store_const", const=choice, help=h)
            ap.set_defaults(**{p.name: p.default})
            continue
        flags = p.flags or (p.option,)
        if p.type is bool:
            target(p).add_argument(*flags, dest=p.name, action="store_true", help=p.help)
            continue
        default = list(p.default) if isinstance(p.default, list) else p.default   # each parser its own list
        kw = dict(dest=p.name, default=default, help=p.help)
        if p.type is not str:
            kw["type"] = p.type
        for key in ("choices", "nargs", "metavar"):
            if getattr(p, key) is not None:
                kw[key] = getattr(p, key)
        target(p).add_argument(*flags, **kw)
    return ap


def table_params(params: Sequence[Param]) -> List[Param]:
    return [p for p in params if p.table]


def table_defaults(params: Sequence[Param]) -> Dict[str, Any]:
    """The columns a yade-batch table may give, with their defaults (TABLE_DEFAULTS)."""
    return {p.column_name: p.column_default for p in table_params(params)}


def _given(p: Param, value) -> bool:
    """Whether a row's value gives the option (else the script's default applies)."""
    if p.always:
        return True
    d = p.column_default
    if isinstance(d, (int, float)) and d < 0:
        return float(value) >= 0               # a negative default: "the campaign's own"
    if p.type is bool:
        return bool(int(value or 0))
    return bool(value)


def _text(p: Param, value) -> str:
    if p.type is float:
        return repr(float(value))              # repr: the float exactly as the table gave it
    if p.type is int:
        return str(int(value))
    return str(value)


def row_argv(row, params: Sequence[Param]) -> List[str]:
    """A table row (attributes named as the columns, e.g. yade.params.table) as the script's
    options, in the order of params."""
    argv: List[str] = []
    for p in table_params(params):
        value = getattr(row, p.column_name)
        if not _given(p, value):
            continue
        if p.switch:
            argv.append("--" + str(value))
        elif p.type is bool:
            argv.append(p.option)
        else:
            argv += [p.option, _text(p, value)]
    return argv


def batch_row_argv(params: Sequence[Param]) -> Optional[List[str]]:
    """The options of this yade-batch job's row (yade.params.table, read with the columns'
    defaults); None outside a batch (the script's own command line is used)."""
    from studies.core.yade_host import read_table_row
    row = read_table_row(table_defaults(params))
    return None if row is None else row_argv(row, params)


def config_kwargs(args, params: Sequence[Param]) -> Dict[str, Any]:
    """{config keyword: parsed value} of the params that feed the configuration function as
    they are (Param.config)."""
    return {p.config: getattr(args, p.name) for p in params if p.config}


# The options every study's command line shares (studies.core.runner.resume_mode reads them).
RESUME = Param("resume", bool, help="require a checkpoint and resume from it", group="resume", table=False)
FRESH = Param("fresh", bool, help="ignore and replace an existing checkpoint", group="resume", table=False)
RUN_PARAMS: Tuple[Param, ...] = (
    RESUME, FRESH,
    Param("no_figures", bool, table=False),
    Param("quiet", bool, table=False),
)
