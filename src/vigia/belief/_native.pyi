"""Types of the C vector kernel (``_native.c``; see its opening comment)."""

import numpy as np

def available() -> bool: ...
def posterior(belief: object, a: object, z: object, ints: np.ndarray, floats: np.ndarray,
              /) -> np.ndarray | None: ...
def update_one(belief: object, a: int, z: int, ints: np.ndarray, floats: np.ndarray,
               out: np.ndarray, /) -> float: ...
def update_batch(beliefs: np.ndarray, actions: np.ndarray, observations: np.ndarray,
                 ints: np.ndarray, floats: np.ndarray, out: np.ndarray, status: np.ndarray,
                 threads: int, /) -> None: ...

LANES: int
ISA: str
HEADER: int
FIELDS: int
BLOCK_SPARSE: int
STACK_STATES: int
BELIEF_TOLERANCE: float

def keys() -> tuple[int, ...]: ...
