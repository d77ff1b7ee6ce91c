# Type stubs of the extension module gastric_mill._core (crates/gastric-mill-py/src/py.rs).
from typing import Any, Callable, Dict, List, Optional, Tuple

import numpy as np

__version__: str
THETA: List[str]
PATHS: List[str]
MUSCLES: List[str]
CUSPS: List[str]

class GastricMillError(ValueError): ...
class ConfigError(GastricMillError): ...
class InputError(GastricMillError): ...
class LimitError(GastricMillError): ...
class RunError(GastricMillError): ...
class OutputError(GastricMillError): ...

class RunData:
    """What saving a run's folder needs (in a run's dict as `data`)."""
    def save(self, out: str) -> Tuple[str, List[str]]: ...
    def spikes(self) -> Dict[str, Dict[str, np.ndarray]]: ...
    def rates(self) -> Optional[Dict[str, np.ndarray]]: ...

def sweep(
    path: str,
    set: Optional[List[str]] = None,
    threads: Optional[int] = None,
    progress: Optional[Callable[[float], Any]] = None,
    analyse: Optional[List[str]] = None,
    bootstrap: int = 1000,
) -> Dict[str, Any]: ...
def local_sensitivity(path: str, set: Optional[List[str]] = None, step: float = 0.01) -> Dict[str, Any]: ...

def fit_gm1(
    data: str,
    config: str,
    set: Optional[List[str]] = None,
    progress: Optional[Callable[[int, int, float], Any]] = None,
) -> Dict[str, Any]: ...

def fit_gm1_traces(
    name: str,
    manifest: str,
    files: Dict[str, str],
    config: str,
    set: Optional[List[str]] = None,
    progress: Optional[Callable[[int, int, float], Any]] = None,
) -> Dict[str, Any]: ...
def default_limits() -> Dict[str, float]: ...
def isometric(path: str, set: Optional[List[str]] = None) -> Dict[str, np.ndarray]: ...
def isometric_protocol(path: str, set: Optional[List[str]] = None) -> List[Dict[str, Any]]: ...

class Model:
    def __init__(self, path: Optional[str] = None, set: Optional[List[str]] = None) -> None: ...
    @property
    def hash(self) -> str: ...
    @property
    def muscles(self) -> List[str]: ...
    @property
    def overrides(self) -> List[str]: ...
    def run_pattern(
        self,
        pattern: str,
        duration: Optional[float] = None,
        integrator: Optional[str] = None,
        lag_check: bool = True,
        set: Optional[List[str]] = None,
        progress: Optional[Callable[[float], Any]] = None,
        settings: Optional[Dict[str, float]] = None,
    ) -> Dict[str, Any]: ...
    def run_spike_csv(
        self,
        path: str,
        duration: Optional[float] = None,
        integrator: Optional[str] = None,
        lag_check: bool = True,
        progress: Optional[Callable[[float], Any]] = None,
        settings: Optional[Dict[str, float]] = None,
    ) -> Dict[str, Any]: ...
    def run_spike_table(
        self,
        spikes: Dict[str, Dict[str, List[float]]],
        name: str = "spikes",
        duration: Optional[float] = None,
        integrator: Optional[str] = None,
        lag_check: bool = True,
        progress: Optional[Callable[[float], Any]] = None,
        settings: Optional[Dict[str, float]] = None,
    ) -> Dict[str, Any]: ...
    def run_network(
        self,
        network: Optional[str] = None,
        closed: bool = True,
        modulator: Optional[str] = None,
        duration: Optional[float] = None,
        integrator: Optional[str] = None,
        lag_check: bool = True,
        progress: Optional[Callable[[float], Any]] = None,
        settings: Optional[Dict[str, float]] = None,
    ) -> Dict[str, Any]: ...
