"""The tasks, one file each (``scenarios/tasks/NAME.py``); importing this package registers them all.

A new task is one file with one :class:`~scenarios.tasks.base.Task` subclass decorated with
:func:`~scenarios.tasks.base.register`: put it here to have it always, or load it from anywhere with
:func:`load_task_file`.
"""

import importlib
import pkgutil

from scenarios.plugins import import_user_module
from scenarios.tasks.base import REGISTRY, Task, UnknownTaskError, ViaPointTask, register
from scenarios.tasks.facts import FrameFact, TaskFacts

for _mod in pkgutil.iter_modules(__path__):
    if _mod.name not in ("base", "facts") and not _mod.name.startswith("_"):
        importlib.import_module(f"{__name__}.{_mod.name}")


def load_task_file(path: str) -> list[str]:
    """Import a task file outside this package (its ``@register`` classes join the registry).

    Returns the names it registered. A new task is one file: put it in
    ``scenarios/tasks/`` to have it always, or load it from anywhere with this.

    Raises:
        UnknownTaskError: the file does not exist, fails to import or registers no task.
    """
    before = set(REGISTRY)
    try:
        import_user_module(str(path), UnknownTaskError, what="task")
    except UnknownTaskError:
        raise
    except Exception as exc:
        raise UnknownTaskError(f"task file {path!r}: importing it raised {type(exc).__name__}: {exc}") from None
    new = sorted(set(REGISTRY) - before)
    if not new and not any(getattr(c, "__module__", "").startswith("tpinfer_user_") for c in REGISTRY.values()):
        raise UnknownTaskError(f"task file {path!r} registers no task; decorate its Task class with @register")
    return new


def task_names() -> list[str]:
    """Names of all registered tasks, sorted."""
    return sorted(REGISTRY)


def get_task(name: str) -> Task:
    """A new instance of the task ``name``, or :class:`UnknownTaskError`."""
    names = task_names()
    if name not in REGISTRY:
        raise UnknownTaskError(f"unknown task {name!r}; choose one of {', '.join(names)}")
    return REGISTRY[name]()


__all__ = ["FrameFact", "REGISTRY", "Task", "TaskFacts", "UnknownTaskError", "ViaPointTask", "get_task",
           "load_task_file", "register", "task_names"]
