"""Online roadmap-quality metrics and convergence verdicts for sampling-based motion
planners, in the planner's own process (docs/python.md)."""

from typing import Callable, List, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str
DEFAULT_CONFIDENCE: float

FloatArray = npt.NDArray[np.float64]
Configuration = Union[FloatArray, Sequence[float]]
Configurations = Union[FloatArray, Sequence[Sequence[float]]]
Ids = Union[npt.NDArray[np.integer], Sequence[int]]
Pairs = Union[npt.NDArray[np.integer], Sequence[Tuple[int, int]]]
Visible = Callable[[FloatArray, FloatArray], bool]

class MonitorError(Exception):
    """The monitor's state refuses the call; the monitor is unchanged."""

    call: int  # threaded=True, raised by a later call: the refused call's number

class DuplicateIdError(MonitorError):
    """A node id exists already, or a removed node came back with another configuration."""

class UnknownNodeError(MonitorError):
    """A node id is not a node of the roadmap."""

class NoSuchEdgeError(MonitorError):
    """Both nodes exist but no edge joins them."""

class RoadmapFullError(MonitorError):
    """The roadmap holds the most nodes the monitor can index (2^32 - 2)."""

class PoisonedError(MonitorError):
    """An earlier failure left this monitor unusable."""

class Scene:
    """A built-in scene or a scene file, asked in Rust without the GIL."""

    def __init__(self, scene: str, /) -> None: ...
    @staticmethod
    def from_json(text: str, name: str = "inline") -> Scene: ...
    @staticmethod
    def builtin_names() -> list[str]: ...
    @property
    def name(self) -> str: ...
    @property
    def dimension(self) -> int: ...
    @property
    def lower(self) -> FloatArray: ...
    @property
    def upper(self) -> FloatArray: ...
    @property
    def fingerprint(self) -> int: ...
    def is_valid(self, q: Configuration) -> bool: ...
    def visible(self, p: Configuration, q: Configuration) -> bool: ...
    def sample_witnesses(self, count: int, seed: int = 0) -> FloatArray: ...

class MonitorConfig:
    """How to build a monitor; immutable, checked when made (ValueError)."""

    def __init__(
        self,
        dimension: int,
        witnesses: Optional[Configurations] = None,
        *,
        witness_count: Optional[int] = None,
        seed: int = 0,
        usable_fraction: float = 0.01,
        usable_basis: str = "largest",
        criterion: str = "confident",
        node_cap: Optional[int] = None,
        confidence: float = 0.95,
    ) -> None: ...
    @property
    def dimension(self) -> int: ...
    @property
    def witnesses(self) -> FloatArray: ...
    @property
    def witness_count(self) -> Optional[int]: ...
    @property
    def usable_fraction(self) -> float: ...
    @property
    def usable_basis(self) -> str: ...
    @property
    def criterion(self) -> str: ...
    @property
    def confidence(self) -> float: ...

class Figures:
    """The docs/metrics.md §2 figures of the roadmap now."""

    nodes: int
    edges: int
    components: int
    usable_components: int
    largest_component: int
    witnesses: int
    witness_connectable: int
    coverage: float
    witness_queries: int
    connectivity: float
    efficiency: float
    coverage_low: float
    coverage_high: float
    connectivity_low: float
    connectivity_high: float
    @property
    def coverage_interval(self) -> Tuple[float, float]: ...
    @property
    def connectivity_interval(self) -> Tuple[float, float]: ...
    def to_dict(self) -> dict[str, object]: ...

class Report:
    """One checkpoint's report: the docs/metrics.md §6 replay figures and the verdict."""

    checkpoint: int
    nodes: int
    edges: int
    components: int
    usable_components: int
    largest_component: int
    witnesses: int
    witness_connectable: int
    coverage: float
    witness_queries: int
    connectivity: float
    efficiency: float
    coverage_low: float
    coverage_high: float
    connectivity_low: float
    connectivity_high: float
    revealing: int
    trapped: int
    new_nodes: int
    oracle_calls: int
    ruled_out_chance: float
    quiet_nodes: int
    witness_unreached: int
    converged: bool
    stopped_by: Optional[str]
    @property
    def figures(self) -> Figures: ...
    @property
    def coverage_interval(self) -> Tuple[float, float]: ...
    @property
    def connectivity_interval(self) -> Tuple[float, float]: ...
    def to_dict(self) -> dict[str, object]: ...

class Monitor:
    """The roadmap monitor in this process."""

    def __init__(
        self,
        config: MonitorConfig,
        scene: Union[str, Scene, None] = None,
        *,
        visible: Optional[Visible] = None,
        lower: Optional[Configuration] = None,
        upper: Optional[Configuration] = None,
        rollback: bool = True,
        threaded: bool = False,
        queue: int = 64,
    ) -> None:
        """``threaded=True``: the work runs on a thread of its own (docs/background.md).
        add_*/remove_* queue the call (argument errors raise at once); a refusal of the
        monitor (same class and message as inline, with ``call``: the refused call's
        number, add_*/remove_* calls counted from 0) is raised by the next add_*,
        remove_*, checkpoint(), figures() or close() after the thread reached it, one per
        call, oldest first; the call that raises it was made. checkpoint(), figures() and
        the reads wait for the thread. At most ``queue`` batches of 128 calls wait; a
        full queue blocks the call (without the GIL)."""
    @staticmethod
    def restore(
        snapshot: bytes,
        scene: Union[str, Scene, None] = None,
        *,
        visible: Optional[Visible] = None,
        lower: Optional[Configuration] = None,
        upper: Optional[Configuration] = None,
        rollback: bool = True,
        threaded: bool = False,
        queue: int = 64,
    ) -> Monitor: ...
    def add_node(self, id: int, q: Configuration) -> None: ...
    def add_nodes(self, ids: Ids, qs: Configurations, edges: Optional[Pairs] = None) -> int:
        """Edges new; threaded: edges given (queued)."""
    def add_edge(self, a: int, b: int) -> bool:
        """Whether new; threaded: True (queued)."""
    def add_edges(self, pairs: Pairs) -> int:
        """Edges new; threaded: edges given (queued)."""
    def remove_edge(self, a: int, b: int) -> None: ...
    def remove_node(self, id: int) -> None: ...
    def checkpoint(self) -> Report: ...
    def request_checkpoint(self) -> None:
        """Threaded: queued, without waiting; inline: taken now. Its report comes
        through next_report() or wait_reports()."""
    def next_report(self) -> Optional[Report]:
        """The oldest requested report that has arrived, or None; never waits."""
    def wait_reports(self) -> List[Report]:
        """Waits for every requested checkpoint; the reports not taken yet."""
    def figures(self) -> Figures: ...
    def converged(self) -> bool: ...
    def should_stop(self) -> bool: ...
    def snapshot(self) -> bytes: ...
    def contains_node(self, id: int) -> bool: ...
    def configuration(self, id: int) -> Optional[FloatArray]: ...
    def close(self) -> None:
        """Threaded: waits for the thread, joins it, goes on inline; raises the oldest
        refusal not raised yet."""
    def __enter__(self) -> Monitor: ...
    def __exit__(self, exc_type: object = None, exc_value: object = None, traceback: object = None) -> bool: ...
    @property
    def threaded(self) -> bool: ...
    @property
    def last_report(self) -> Optional[Report]: ...
    @property
    def config(self) -> MonitorConfig: ...
    @property
    def witnesses(self) -> FloatArray: ...
    @property
    def dimension(self) -> int: ...
    @property
    def nodes(self) -> int: ...
    @property
    def edges(self) -> int: ...
    @property
    def components(self) -> int: ...
    @property
    def oracle_calls(self) -> int: ...
    @property
    def poisoned(self) -> bool: ...
    def __len__(self) -> int: ...
