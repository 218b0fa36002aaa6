"""Gaussian RBF networks (paper Eqs. 19-25): hidden units, output, offline training with momentum.

    h_k(x)  = exp(-||x - c_k||^2 / b_k^2)                            (Eq. 19), base width b = 2
    f_hat   = W^T h(x)                                               (Eq. 21)
    E       = 1/2 mean over the samples of (f_hat - f)^2             (Eq. 24, the error index)
    dw      = -eta dE/dw = -eta mean((f_hat - f) h)                  (Eq. 25)
    w(t)    = w(t-1) + dw + alpha (w(t-1) - w(t-2))                  (Eq. 25, momentum)

The network is linear in its weights; the centres and widths are fixed (chosen, not trained). A network's
default centres put unit k at c_k = a_k (1, ..., 1) with a_k evenly spaced in [-1, 1], the usual choice for
inputs of order one (the controller's network has its own, :func:`flexrobot.control.asmnn.asmnn_centers`, on
inputs that the controller normalises first). In the controller the network is 5-n-1 per drive with the input x_i = [e_i, e_dot_i,
three trajectory inputs]: by default the desired platform position (P_d,x, P_d,y, P_d,z); the paper's
(P_d,i, P_d_dot,i, P_d_ddot,i) of Section 5.3 (:func:`asmnn_input`) is one of the ASMNN's choices
(:data:`flexrobot.control.asmnn.TRAJECTORY_INPUTS`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from ..errors import FlexrobotError

#: Base width b of the Gaussian units (paper Section 5.3).
PAPER_WIDTH = 2.0
#: Inputs of the controller's network: e, e_dot and three trajectory inputs (default P_d,x, P_d,y, P_d,z).
N_INPUTS = 5


def check_hidden_units(n_hidden) -> int:
    """Validated number of hidden units (an integer >= 1).

    Parameters
    ----------
    n_hidden : int
        The number asked for.

    Examples
    --------
    >>> check_hidden_units(5)
    5
    >>> check_hidden_units(2.5)
    Traceback (most recent call last):
    ...
    flexrobot.errors.FlexrobotError: hidden units 2.5: must be an integer >= 1
    """
    if isinstance(n_hidden, bool) or not isinstance(n_hidden, (int, np.integer)) or n_hidden < 1:
        raise FlexrobotError(f"hidden units {n_hidden!r}: must be an integer >= 1")
    return int(n_hidden)


def default_centers(n_hidden: int, n_inputs: int = N_INPUTS, low: float = -1.0, high: float = 1.0) -> np.ndarray:
    """Centres (n_hidden, n_inputs): unit k at a_k (1, ..., 1), a_k evenly spaced in [low, high].

    Parameters
    ----------
    n_hidden : int
        Hidden units.
    n_inputs : int
        Input dimension.
    low, high : float
        The range of a_k.

    Examples
    --------
    >>> default_centers(3, 2)
    array([[-1., -1.],
           [ 0.,  0.],
           [ 1.,  1.]])
    """
    n_hidden = check_hidden_units(n_hidden)
    a = np.linspace(low, high, n_hidden) if n_hidden > 1 else np.array([0.5 * (low + high)])
    return np.repeat(a[:, None], n_inputs, axis=1)


def gaussian_units(x, centers: np.ndarray, widths) -> np.ndarray:
    """Hidden-layer outputs h_k = exp(-||x - c_k||^2 / b_k^2) (Eq. 19).

    Parameters
    ----------
    x : array (..., n_inputs)
        Inputs (one or many).
    centers : array (n_hidden, n_inputs)
        c_k.
    widths : float or array (n_hidden,)
        b_k.

    Returns
    -------
    ndarray (..., n_hidden)

    Examples
    --------
    >>> gaussian_units([1.0, 0.0], np.array([[0.0, 0.0], [1.0, 0.0]]), 2.0)   # exp(-1/4), exp(0)
    array([0.77880078, 1.        ])
    """
    x = np.asarray(x, dtype=float)
    d2 = np.sum((x[..., None, :] - centers) ** 2, axis=-1)
    return np.exp(-d2 / np.asarray(widths, dtype=float) ** 2)


def asmnn_input(e, e_dot, p_d, p_dot_d, p_ddot_d) -> np.ndarray:
    """The network inputs of the three drives, rows x_i = [e_i, e_dot_i, P_d,i, P_d_dot,i, P_d_ddot,i].

    Parameters
    ----------
    e, e_dot : array (3,)
        Tracking error (rad) and its rate (rad/s) in drive coordinates.
    p_d, p_dot_d, p_ddot_d : array (3,)
        Desired platform centre (m), velocity (m/s), acceleration (m/s^2); drive i takes axis i (X, Y, Z).

    Returns
    -------
    ndarray (3, 5)

    Examples
    --------
    >>> asmnn_input(np.zeros(3), np.zeros(3), [0.1, 0.0, -0.7], np.zeros(3), np.zeros(3))[2]   # drive 3: the Z axis
    array([ 0. ,  0. , -0.7,  0. ,  0. ])
    """
    return np.column_stack([e, e_dot, p_d, p_dot_d, p_ddot_d]).astype(float)


@dataclass
class TrainingResult:
    """Outcome of :func:`train_momentum`.

    Attributes
    ----------
    weights : ndarray (n_hidden,)
        The trained weights.
    error_index : ndarray (steps + 1,)
        E (Eq. 24) before the first and after every update.
    steps_to_target : int or None
        First step at which E <= target_error (None if never or no target).
    seed : int
        The seed used (initial weights, mini-batches).

    Examples
    --------
    >>> result = train_momentum(np.eye(2), [1.0, 2.0], max_steps=100, target_error=1e-3)
    >>> result.steps, result.steps_to_target, result.weights.round(3)
    (100, 15, array([1., 2.]))
    """

    weights: np.ndarray
    error_index: np.ndarray
    steps_to_target: int | None
    seed: int

    @property
    def steps(self) -> int:
        """Number of updates made.

        Examples
        --------
        >>> train_momentum(np.eye(2), [1.0, 2.0], max_steps=10).steps
        10
        """
        return len(self.error_index) - 1

    @property
    def final_error(self) -> float:
        """E after the last update.

        Examples
        --------
        >>> train_momentum(np.eye(2), [1.0, 2.0], max_steps=200).final_error < 1e-12
        True
        """
        return float(self.error_index[-1])


@njit(cache=True)
def _momentum_kernel(h, y, w, eta, alpha, batches, target, stop_at_target, errors):
    """The updates of :func:`train_momentum` in compiled code: w (n,) is updated in place, errors[k] = E after
    k updates (E = 1/2 mean((h w - y)^2) over all samples, Eq. 24); ``batches`` (steps, b): each update's sample
    indices, or (steps, 0) for all samples; target < 0: none. Returns (updates made, first step with
    E <= target or -1, step at which E became non-finite or 0)."""
    n_samples, n_hidden = h.shape
    full = batches.shape[1] == 0
    r = np.empty(n_samples)
    grad, w_prev = np.empty(n_hidden), w.copy()

    def residual_error(w, r):
        acc = 0.0
        for j in range(n_samples):
            rj = -y[j]
            for c in range(n_hidden):
                rj += h[j, c] * w[c]
            r[j] = rj
            acc += rj * rj
        return 0.5 * (acc / n_samples)

    errors[0] = residual_error(w, r)
    reached = 0 if target >= 0.0 and errors[0] <= target else -1
    steps = batches.shape[0]
    for step in range(1, steps + 1):
        if reached >= 0 and stop_at_target:
            return step - 1, reached, 0
        grad[:] = 0.0
        if full:
            for j in range(n_samples):
                for c in range(n_hidden):
                    grad[c] += h[j, c] * r[j]
            count = n_samples
        else:
            count = batches.shape[1]
            for b in range(count):
                j = batches[step - 1, b]
                rj = -y[j]
                for c in range(n_hidden):
                    rj += h[j, c] * w[c]
                for c in range(n_hidden):
                    grad[c] += h[j, c] * rj
        for c in range(n_hidden):
            w_new = w[c] - eta * (grad[c] / count) + alpha * (w[c] - w_prev[c])
            w_prev[c] = w[c]
            w[c] = w_new
        errors[step] = residual_error(w, r)
        if not np.isfinite(errors[step]):
            return step, reached, step
        if reached < 0 and target >= 0.0 and errors[step] <= target:
            reached = step
    return steps, reached, 0


def train_momentum(
    features,
    targets,
    eta: float = 0.2,
    alpha: float = 0.8,
    max_steps: int = 5000,
    target_error=None,
    stop_at_target: bool = False,
    initial_weights=None,
    init_scale: float = 0.1,
    batch_size=None,
    seed: int = 0,
) -> TrainingResult:
    """Gradient descent with momentum on the output weights (Eqs. 24-25).

    Parameters
    ----------
    features : array (NS, n_hidden)
        Hidden-layer outputs h(x) of the NS samples.
    targets : array (NS,)
        f(x) of the samples.
    eta : float
        Learning rate, > 0 (the paper: in (0, 1)).
    alpha : float
        Momentum factor in [0, 1).
    max_steps : int
        Number of updates at most.
    target_error : float, optional
        Error index at which the target counts as reached (for "steps to target", Table 3).
    stop_at_target : bool
        Stop at the first step that reaches ``target_error``.
    initial_weights : array (n_hidden,), optional
        Start here; otherwise normal(0, init_scale) from ``seed``.
    init_scale : float
        Standard deviation of the random initial weights.
    batch_size : int, optional
        Samples per update (random, from ``seed``); default all (batch gradient).
    seed : int
        Seed of the random generator.

    Returns
    -------
    TrainingResult

    Raises
    ------
    FlexrobotError
        On bad shapes or parameters, or if the error index diverges (lower ``eta``).

    Examples
    --------
    >>> h = np.array([[1.0, 0.5], [0.5, 1.0], [0.2, 0.9]])   # hidden outputs of 3 samples
    >>> result = train_momentum(h, h @ [2.0, -1.0], eta=0.5, max_steps=2000)
    >>> result.weights.round(4), bool(result.error_index[0] > result.final_error)
    (array([ 2., -1.]), True)
    """
    h = np.asarray(features, dtype=float)
    y = np.asarray(targets, dtype=float)
    if h.ndim != 2 or y.shape != (h.shape[0],) or h.shape[0] == 0:
        raise FlexrobotError(f"training: features {h.shape} and targets {y.shape} do not match (NS, n) and (NS,)")
    if not eta > 0.0:
        raise FlexrobotError(f"learning rate eta = {eta!r}: must be > 0")
    if not 0.0 <= alpha < 1.0:
        raise FlexrobotError(f"momentum alpha = {alpha!r}: must be in [0, 1)")
    rng = np.random.default_rng(seed)
    n_samples, n_hidden = h.shape
    if initial_weights is None:
        w = rng.normal(0.0, init_scale, n_hidden)
    else:
        w = np.array(initial_weights, dtype=float).reshape(n_hidden)
    steps = int(max_steps)
    if batch_size is None:
        batches = np.zeros((steps, 0), dtype=np.int64)
    else:  # the draws of every update first, in order (the generator's sequence)
        size = min(batch_size, n_samples)
        batches = np.array([rng.choice(n_samples, size=size, replace=False) for _ in range(steps)],
                           dtype=np.int64).reshape(steps, size)
    errors = np.empty(steps + 1)
    target = -1.0 if target_error is None else float(target_error)
    with np.errstate(over="ignore", invalid="ignore"):
        done, reached, diverged = _momentum_kernel(np.ascontiguousarray(h), np.ascontiguousarray(y), w, float(eta),
                                                   float(alpha), batches, target, bool(stop_at_target), errors)
    if diverged:
        raise FlexrobotError(f"training diverged at step {diverged} (eta = {eta}, alpha = {alpha}): lower eta")
    return TrainingResult(weights=w, error_index=errors[:done + 1].copy(),
                          steps_to_target=None if reached < 0 else int(reached), seed=seed)



class RBFNetwork:
    """A single-output Gaussian RBF network n_inputs-n_hidden-1 (Eqs. 19-21).

    Parameters
    ----------
    n_inputs : int
        Input dimension.
    n_hidden : int
        Hidden units (>= 1).
    width : float
        Base width b of every unit (> 0); the paper's 2.
    centers : array (n_hidden, n_inputs), optional
        Default :func:`default_centers`.
    weights : array (n_hidden,), optional
        Default zeros.

    Examples
    --------
    >>> net = RBFNetwork(n_inputs=5, n_hidden=4)
    >>> net.centers.shape, float(net.predict(np.zeros(5)))   # untrained: zero weights
    ((4, 5), 0.0)
    """

    def __init__(self, n_inputs: int = N_INPUTS, n_hidden: int = 5, width: float = PAPER_WIDTH, centers=None,
                 weights=None):
        self.n_hidden = check_hidden_units(n_hidden)
        if not (np.isfinite(width) and width > 0.0):
            raise FlexrobotError(f"RBF base width {width!r}: must be > 0")
        self.centers = default_centers(self.n_hidden, n_inputs) if centers is None else np.array(centers, dtype=float)
        if self.centers.shape != (self.n_hidden, n_inputs):
            raise FlexrobotError(f"RBF centres: expected shape {(self.n_hidden, n_inputs)}, got {self.centers.shape}")
        self.widths = np.full(self.n_hidden, float(width))
        self.weights = np.zeros(self.n_hidden) if weights is None else np.array(weights, dtype=float).reshape(self.n_hidden)

    def hidden(self, x) -> np.ndarray:
        """h(x) (..., n_hidden) (Eq. 19).

        Parameters
        ----------
        x : array_like (..., n_inputs)
            Inputs.

        Examples
        --------
        >>> net = RBFNetwork(n_inputs=1, n_hidden=3, width=1.0, centers=[[-1.0], [0.0], [1.0]], weights=[1.0, 2.0, 3.0])
        >>> net.hidden([0.0]).round(4)
        array([0.3679, 1.    , 0.3679])
        """
        return gaussian_units(x, self.centers, self.widths)

    def predict(self, x):
        """f_hat(x) = W^T h(x) (Eq. 21).

        Parameters
        ----------
        x : array_like (..., n_inputs)
            Inputs.

        Examples
        --------
        >>> net = RBFNetwork(n_inputs=1, n_hidden=3, width=1.0, centers=[[-1.0], [0.0], [1.0]], weights=[1.0, 2.0, 3.0])
        >>> round(float(net.predict([0.0])), 4)   # 1 e^-1 + 2 + 3 e^-1
        3.4715
        """
        return self.hidden(x) @ self.weights

    def fit(self, x, y, **kwargs) -> TrainingResult:
        """Train the weights offline by :func:`train_momentum`; keeps the result.

        Parameters
        ----------
        x : array_like (NS, n_inputs)
            Sample inputs.
        y : array_like (NS,)
            Targets f(x).
        **kwargs
            Passed on to :func:`train_momentum` (``eta``, ``alpha``, ``max_steps``, ...).

        Examples
        --------
        >>> x = np.linspace(-np.pi, np.pi, 200)[:, None]
        >>> net = RBFNetwork(n_inputs=1, n_hidden=9, width=1.0, centers=np.linspace(-np.pi, np.pi, 9)[:, None])
        >>> result = net.fit(x, np.sin(x[:, 0]), eta=0.5, alpha=0.8, max_steps=3000)
        >>> bool(result.final_error < 1e-3), bool(np.array_equal(net.weights, result.weights))
        (True, True)
        """
        result = train_momentum(self.hidden(x), y, **kwargs)
        self.weights = result.weights
        return result
