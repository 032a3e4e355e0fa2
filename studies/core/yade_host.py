"""Whether this code runs inside YADE's interpreter (yade [-n] -x script.py, yade-batch jobs): the
yade module is loaded and YADE's builtin O exists. From plain /usr/bin/python3, yade is not
imported by asking."""
import builtins
import os
import sys


def in_yade() -> bool:
    return "yade" in sys.modules and hasattr(builtins, "O")


def in_batch() -> bool:
    """A yade-batch or Slurm-array job (the row's YADE_BATCH=TABLE:LINE is set)."""
    return bool(os.environ.get("YADE_BATCH"))


def wait_if_batch() -> None:
    """Under yade-batch, tell the batch this job is done (a no-op elsewhere)."""
    if in_yade():
        from yade import utils
        utils.waitIfBatch()


def file_error_line(exc):
    """One line for a file error: the file and what is wrong with it; None if exc is not one."""
    from engine_ext.state_io import StateFileError
    from studies.specimen.format import SpecimenFileError
    if isinstance(exc, (SpecimenFileError, StateFileError)):
        return str(exc).splitlines()[0]
    if isinstance(exc, OSError) and exc.filename:
        what = exc.strerror or type(exc).__name__
        hint = " (an output folder's path names a file)" if isinstance(exc, (NotADirectoryError, FileExistsError)) else ""
        return f"{exc.filename}: {what}{hint}"
    return None


def entry(main, *args, **kwargs):
    """A study script's entry: refused options exit with status 2 and the one-line message
    (naming the parameter and the allowed range); so do file errors (a missing, truncated or
    corrupted specimen or checkpoint, an output path that is a file, an unwritable folder),
    with the file named and no traceback."""
    try:
        return main(*args, **kwargs)
    except ValueError as exc:
        line = file_error_line(exc) or str(exc)
        print(f"error: {line}", file=sys.stderr, flush=True)
        sys.exit(2)
    except Exception as exc:
        line = file_error_line(exc)
        if line is None:
            raise
        print(f"error: {line}", file=sys.stderr, flush=True)
        sys.exit(2)


def read_table_row(defaults):
    """The yade-batch row of this job (yade.params.table, the columns read with these defaults:
    utils.readParamsFromTable), or None outside a batch."""
    from yade import utils
    utils.readParamsFromTable(noTableOk=True, **defaults)
    from yade.params import table
    if not utils.runningInBatch() or not os.environ.get("YADE_BATCH"):
        return None
    return table


def script_argv(argv, table_argv):
    """The options of a study script: argv if given, else a yade-batch row's (table_argv(), None
    outside a batch), else the command line's."""
    if argv is not None:
        return argv
    if in_yade():
        t = table_argv()
        if t is not None:
            return t
    return sys.argv[1:]
