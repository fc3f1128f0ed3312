"""Engines: where atlas points are solved, behind one interface (base.Engine), one module each
(serial.py, processes.py, dask.py), listed in registry.py; the driver picks one by its name."""
from .base import Engine, cores, worker_cap
from .dask import DaskEngine, SchedulerUnavailable, check_scheduler
from .processes import ProcessEngine
from .serial import SerialEngine

__all__ = ["Engine", "SerialEngine", "ProcessEngine", "DaskEngine", "SchedulerUnavailable", "check_scheduler",
           "worker_cap", "cores"]
