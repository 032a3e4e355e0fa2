"""Whether this code runs inside YADE's interpreter (yade [-n] -x script.py, yade-batch jobs): the
yade module is loaded and YADE's builtin O exists. From plain /usr/bin/python3, yade is not
imported by asking."""
import builtins
import sys


def in_yade() -> bool:
    return "yade" in sys.modules and hasattr(builtins, "O")
