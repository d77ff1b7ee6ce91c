# Type stubs of the extension module gastric_mill._core (crates/gastric-mill-py/src/py/).
from typing import Any, Callable, Dict, List, Optional, Tuple, Union, final

import numpy as np

__all__ = [
    "Model", "sweep", "default_limits", "local_sensitivity", "infer", "fit_gm1", "fit_gm1_traces",
    "isometric", "isometric_protocol", "view_page", "GastricMillError", "ConfigError", "InputError",
    "LimitError", "RunError", "OutputError", "RunData", "THETA", "PATHS", "MUSCLES", "CUSPS",
    "__version__",
]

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

@final
class RunData:
    """What saving a run's folder needs (in a run's dict as `data`)."""
    def save(self, out: str) -> Tuple[str, List[str]]: ...
    def spikes(self) -> Dict[str, Dict[str, np.ndarray]]: ...
    def rates(self) -> Optional[Dict[str, np.ndarray]]: ...

def sweep(
    path: str,
    set: Union[None, Dict[str, Any], List[str]] = None,
    threads: Optional[int] = None,
    progress: Optional[Callable[[int, int], Any]] = None,
    analyse: Optional[List[str]] = None,
    bootstrap: int = 1000,
    out: Optional[str] = None,
    resume: bool = False,
) -> Dict[str, Any]: ...
def view_page(title: str, runs: List[RunData]) -> str: ...
def infer(path: str, set: Union[None, Dict[str, Any], List[str]] = None, checkpoint: Optional[str] = None, progress: Optional[Callable[[int, float, int], Any]] = None) -> Dict[str, Any]: ...
def local_sensitivity(path: str, set: Union[None, Dict[str, Any], List[str]] = None, step: float = 0.01) -> Dict[str, Any]: ...

def fit_gm1(
    data: str,
    config: str,
    set: Union[None, Dict[str, Any], List[str]] = None,
    progress: Optional[Callable[[int, int, float], Any]] = None,
) -> Dict[str, Any]: ...

def fit_gm1_traces(
    source: str,
    traces: List[Dict[str, Any]],
    config: str,
    set: Union[None, Dict[str, Any], List[str]] = None,
    progress: Optional[Callable[[int, int, float], Any]] = None,
) -> Dict[str, Any]: ...
def default_limits() -> Dict[str, float]: ...
def isometric(path: str, set: Union[None, Dict[str, Any], List[str]] = None) -> Dict[str, np.ndarray]: ...
def isometric_protocol(path: str, set: Union[None, Dict[str, Any], List[str]] = None) -> List[Dict[str, Any]]: ...

@final
class Model:
    def __new__(cls, path: Optional[str] = None, set: Union[None, Dict[str, Any], List[str]] = None) -> Model: ...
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
        set: Union[None, Dict[str, Any], List[str]] = None,
        progress: Optional[Callable[[float, float], Any]] = None,
        settings: Optional[Dict[str, float]] = None,
        stimulate: Optional[List[Tuple[str, float, Optional[float], Optional[float], int, float]]] = None,
    ) -> Dict[str, Any]: ...
    def run_spike_csv(
        self,
        path: str,
        duration: Optional[float] = None,
        integrator: Optional[str] = None,
        lag_check: bool = True,
        progress: Optional[Callable[[float, float], Any]] = None,
        settings: Optional[Dict[str, float]] = None,
        stimulate: Optional[List[Tuple[str, float, Optional[float], Optional[float], int, float]]] = None,
    ) -> Dict[str, Any]: ...
    def run_spike_table(
        self,
        spikes: Dict[str, Dict[str, List[float]]],
        name: str = "spikes",
        duration: Optional[float] = None,
        integrator: Optional[str] = None,
        lag_check: bool = True,
        progress: Optional[Callable[[float, float], Any]] = None,
        settings: Optional[Dict[str, float]] = None,
        source: str = "the spike table",
        stimulate: Optional[List[Tuple[str, float, Optional[float], Optional[float], int, float]]] = None,
    ) -> Dict[str, Any]: ...
    def run_stimulation(
        self,
        stimulate: List[Tuple[str, float, Optional[float], Optional[float], int, float]],
        duration: Optional[float] = None,
        integrator: Optional[str] = None,
        lag_check: bool = True,
        progress: Optional[Callable[[float, float], Any]] = None,
        settings: Optional[Dict[str, float]] = None,
    ) -> Dict[str, Any]: ...
    def muscle_actions(
        self,
        frequency_hz: float = 20.0,
        start: float = 0.0,
        stop: float = 1.0,
        duration: Optional[float] = None,
    ) -> List[Dict[str, Any]]: ...
    def run_network(
        self,
        network: Optional[str] = None,
        closed: bool = True,
        modulator: Optional[str] = None,
        duration: Optional[float] = None,
        integrator: Optional[str] = None,
        lag_check: bool = True,
        progress: Optional[Callable[[float, float], Any]] = None,
        settings: Optional[Dict[str, float]] = None,
    ) -> Dict[str, Any]: ...
