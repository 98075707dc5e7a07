"""issue 10: one error root. Every exception class of the package derives from
:class:`hfd_control.core.errors.HfdError`, and keeps the bases it had before (``ValueError`` for
a config error, ``BagReadError`` for a corrupt chunk), so every ``except`` catches what it did."""
import inspect

import pytest

from hfd_control.bag import errors as bag_errors
from hfd_control.cia402 import errors as cia402_errors
from hfd_control.core import errors as core_errors
from hfd_control.core.errors import HfdError

MODULES = (core_errors, bag_errors, cia402_errors)
#: class -> the bases it must keep (besides the root), from each errors module
KEPT = {
    core_errors.ConfigError: (ValueError,),
    core_errors.DesignError: (RuntimeError,),
    bag_errors.BagCorruptError: (bag_errors.BagReadError, bag_errors.BagError),
    bag_errors.MessageDefinitionError: (bag_errors.BagError,),
    cia402_errors.BusError: (cia402_errors.Cia402Error,),
    cia402_errors.UnitsConfigError: (cia402_errors.Cia402Error,),
}


def _classes():
    for module in MODULES:
        for _, cls in inspect.getmembers(module, inspect.isclass):
            if issubclass(cls, BaseException) and cls.__module__ == module.__name__:
                yield cls


def test_every_error_class_has_the_one_root():
    classes = list(_classes())
    assert {bag_errors.BagError, cia402_errors.Cia402Error} <= set(classes)
    assert [c.__name__ for c in classes if not issubclass(c, HfdError)] == []


@pytest.mark.parametrize('cls,bases', KEPT.items(), ids=lambda x: getattr(x, '__name__', ''))
def test_other_bases_are_kept(cls, bases):
    assert issubclass(cls, bases)


def test_a_bag_error_is_caught_as_hfd_error_not_as_value_error():
    # ``except HfdError`` (hfd_sim.run) now takes bag errors; ``except ValueError`` still does not
    with pytest.raises(HfdError):
        raise bag_errors.BagReadError('x')
    assert not issubclass(bag_errors.BagError, ValueError)
    assert not issubclass(cia402_errors.Cia402Error, ValueError)
