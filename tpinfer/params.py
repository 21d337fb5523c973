"""The scikit-learn estimator contract for tpinfer's estimators (without scikit-learn).

An estimator's parameters are the arguments of its ``__init__``, each stored unchanged under
its own name (``self.reg = reg``); what ``fit`` learns ends in ``_``. :class:`Params` reads the
parameters from the ``__init__`` signature and gives :meth:`Params.get_params`,
:meth:`Params.set_params` and a ``__repr__`` of the parameters that differ from their
defaults; :func:`clone` makes a new unfitted estimator with the same parameters. Both follow
``sklearn.base.BaseEstimator`` / ``sklearn.base.clone``, so scikit-learn's model-selection
tools can drive a tpinfer estimator, but tpinfer imports no scikit-learn for it.
"""

from __future__ import annotations

import copy
import inspect
from typing import Any, Self

from tpinfer.errors import ParameterError

#: The kinds of ``__init__`` parameter an estimator may not have: ``*args`` and ``**kwargs`` hide
#: parameters from :meth:`Params.get_params`.
_VARIADIC = (inspect.Parameter.VAR_POSITIONAL, inspect.Parameter.VAR_KEYWORD)


def _init_parameters(cls: type) -> tuple[inspect.Parameter, ...]:
    """The ``__init__`` parameters of ``cls`` after ``self``; :class:`ParameterError` for ``*args`` / ``**kwargs``."""
    init = cls.__init__
    if init is object.__init__:
        return ()
    params = tuple(inspect.signature(init).parameters.values())[1:]
    hidden = [("*" if p.kind is inspect.Parameter.VAR_POSITIONAL else "**") + p.name
              for p in params if p.kind in _VARIADIC]
    if hidden:
        raise ParameterError(f"{cls.__name__}: an estimator's __init__ must name every parameter (the "
                             f"scikit-learn contract); replace {', '.join(hidden)} by explicit keyword arguments")
    return params


def _same(value: Any, default: Any) -> bool:
    """Whether a parameter value is its default: the same object, or of the same type and ``==``."""
    if value is default:
        return True
    if type(value) is not type(default):
        return False
    try:
        return bool(value == default)
    except (TypeError, ValueError):  # an array's == is element-wise: not a plain default
        return False


class Params:
    """``get_params`` / ``set_params`` / ``__repr__`` from the ``__init__`` signature (module docstring).

    A subclass's ``__init__`` takes no ``*args`` / ``**kwargs`` (:class:`ParameterError` when the
    class is created) and stores each argument unchanged under its own name. A subclass that
    derives state from its parameters at construction (a validated value) refreshes it in
    :meth:`_parameters_changed`, which :meth:`set_params` calls.
    """

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        _init_parameters(cls)  # refuses *args / **kwargs when the class is created

    @classmethod
    def _param_names(cls) -> tuple[str, ...]:
        """The parameter names, in ``__init__`` order."""
        return tuple(p.name for p in _init_parameters(cls))

    def get_params(self, deep: bool = False) -> dict[str, Any]:
        """The estimator's parameters, ``{name: value}`` in ``__init__`` order.

        Args:
            deep: also ``name__sub`` entries for parameters that are estimators themselves (as
                scikit-learn; no tpinfer estimator has one, so the result is the same either way).
        """
        out: dict[str, Any] = {}
        for name in self._param_names():
            try:
                value = getattr(self, name)
            except AttributeError:
                raise ParameterError(f"{type(self).__name__}: __init__ parameter {name!r} is not stored as "
                                     f"self.{name} (the scikit-learn contract)") from None
            out[name] = value
            if deep and hasattr(value, "get_params") and not isinstance(value, type):
                out.update({f"{name}__{k}": v for k, v in value.get_params(deep=True).items()})
        return out

    def set_params(self, **params: Any) -> Self:
        """Set parameters by name (``name__sub`` for a parameter of a nested estimator); return self.

        Unknown names raise :class:`ParameterError` listing the valid ones, before anything is set.
        A value the estimator refuses at once (:meth:`_parameters_changed`) leaves every parameter as
        it was.
        """
        valid = self._param_names()
        nested: dict[str, dict[str, Any]] = {}
        for key in params:
            name, _, sub = key.partition("__")
            if name not in valid or (sub and not hasattr(getattr(self, name), "set_params")):
                raise ParameterError(f"{type(self).__name__}.set_params: no parameter {key!r}; the parameters are "
                                     f"{', '.join(valid) or '(none)'}")
            if sub:
                nested.setdefault(name, {})[sub] = params[key]
        before = {name: getattr(self, name) for name in valid}
        try:
            for key, value in params.items():
                if "__" not in key:
                    setattr(self, key, value)
            for name, sub_params in nested.items():
                getattr(self, name).set_params(**sub_params)
            self._parameters_changed()
        except Exception:
            for name, value in before.items():
                setattr(self, name, value)
            raise
        return self

    def _parameters_changed(self) -> None:
        """Called by :meth:`set_params` after it set values: check them, refresh what depends on them."""

    def __repr__(self) -> str:
        defaults = {p.name: p.default for p in _init_parameters(type(self))}
        shown = [f"{name}={value!r}" for name, value in self.get_params().items()
                 if defaults[name] is inspect.Parameter.empty or not _same(value, defaults[name])]
        return f"{type(self).__name__}({', '.join(shown)})"


def clone(estimator: Params) -> Params:
    """A new unfitted estimator of the same class with deep copies of ``estimator``'s parameters.

    As ``sklearn.base.clone``: nothing ``fit`` learned is carried over; a ``random_state``
    Generator is copied with its current state, so the clone draws what the original would.
    """
    if not isinstance(estimator, Params):
        raise ParameterError(f"clone: expected a tpinfer estimator (with get_params), got {type(estimator).__name__}")
    params = copy.deepcopy(estimator.get_params())
    return type(estimator)(**params)


__all__ = ["Params", "clone"]
