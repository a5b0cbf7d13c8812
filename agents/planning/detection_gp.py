"""Gesture-detection success model P(D | d, alpha) (Sec. V-B, eqs 10-11).

Inputs are the distance ``d`` (m) between the agents and the view direction ``alpha`` (rad):
the bearing of the observer as seen from the gesturer's body frame, 0 straight in front of
the gesturer, positive counter-clockwise (towards the gesturer's left). So the right arm is
hidden by the torso for observers on the gesturer's left (alpha around +90 to +160 deg).

Model: Gaussian-process classification with a squared-exponential ARD kernel
(eq 10, L = diag(l_d, l_alpha)) and the cumulative-Gaussian (probit) likelihood of eq 11,
fitted by the Laplace approximation with the length scales, signal amplitude and a constant
prior mean chosen by maximum (approximate) marginal likelihood.

Wrap-around: alpha enters the kernel through (cos alpha, sin alpha) with one shared length
scale l_alpha, i.e. through the chord distance 2 sin(|alpha - alpha'| / 2), so -179 deg and
+179 deg are neighbours and the kernel stays positive definite.

Why hand-written: scikit-learn's GaussianProcessClassifier has only the logistic link and
treats each trial as a separate point; on the 2240 trials of one arm it took about 60 s and
ran its length scales into their bounds (measured here). The trials repeat each
(distance, direction) ten times, so this module groups identical inputs into binomial counts
(224 points per arm instead of 2240) and fits the paper's probit model in well under a
second. No library offers a binomial-probit GP classifier in this environment.

Arms: one model per arm. By default the left arm is the mirror image of the right
(alpha -> -alpha): both arms' trials are pooled into the right arm's frame and one GP is fit,
which doubles the data per input and makes the symmetry exact. ``mirror=False`` fits each
arm on its own trials.

Dataset files are CSV with the header ``distance_m,direction_rad,arm,success``
(arm is ``left`` or ``right``, success 0 or 1). Model files are small JSON documents.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import math
import zipfile
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any, Literal, cast

import numpy as np
from scipy import linalg, optimize
from scipy.interpolate import RegularGridInterpolator
from scipy.special import log_ndtr, ndtr

# threadpoolctl (installed with scikit-learn) ships no type information; used as a context manager only.
from threadpoolctl import threadpool_limits  # pyright: ignore[reportMissingTypeStubs]

from agents.planning.lattice import wrap_angle_rad

Arm = Literal["left", "right"]
ARMS: tuple[Arm, Arm] = ("right", "left")
MODEL_FORMAT = "anchoring.detection-gp"
MODEL_VERSION = 1
POSTERIOR_SUFFIX = ".posterior.npz"
"""Beside a model file: its fitted posterior and table, so that start-up reads rather than fits."""
TRIALS_HEADER = ("distance_m", "direction_rad", "arm", "success")
TABLE_MAX_DISTANCE_M = 4.5
TABLE_STEP_DISTANCE_M = 0.025
TABLE_STEP_DIRECTION_DEG = 2.0


class DetectionModelError(ValueError):
    """A trials or model file that cannot be used; the message says which and why."""


# ----------------------------------------------------------------------------- trials


@dataclass(frozen=True)
class Trials:
    """Gesture-observation trials, one entry per trial; arrays of shape (n,).

    ``distance_m`` >= 0, ``direction_rad`` any real (wrapped by the model), ``arm`` strings
    'left'/'right', ``success`` bool. ``synthetic`` marks data that did not come from the
    observer's detector.
    """

    distance_m: np.ndarray
    direction_rad: np.ndarray
    arm: np.ndarray
    success: np.ndarray
    synthetic: bool = False

    def __post_init__(self) -> None:
        n = len(self.distance_m)
        if not (len(self.direction_rad) == len(self.arm) == len(self.success) == n):
            raise DetectionModelError("trials: distance_m, direction_rad, arm and success differ in length")
        if n == 0:
            raise DetectionModelError("trials: no trials")
        if not (np.isfinite(self.distance_m).all() and np.isfinite(self.direction_rad).all()):
            raise DetectionModelError("trials: distance_m and direction_rad must be finite")
        if (np.asarray(self.distance_m) < 0).any():
            raise DetectionModelError("trials: distance_m must be >= 0")
        bad = set(np.unique(self.arm).tolist()) - set(ARMS)
        if bad:
            raise DetectionModelError(f"trials: arm must be 'left' or 'right', got {sorted(bad)}")

    def __len__(self) -> int:
        return len(self.distance_m)

    def for_arm(self, arm: Arm) -> Trials:
        keep = self.arm == arm
        return Trials(
            self.distance_m[keep], self.direction_rad[keep], self.arm[keep], self.success[keep], self.synthetic
        )


def load_trials(path: str | Path) -> Trials:
    """Read a trials CSV (header distance_m,direction_rad,arm,success)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as error:
        raise DetectionModelError(f"{path}: cannot read: {error.strerror}") from None
    rows = list(csv.reader(io.StringIO(text)))
    if not rows or tuple(h.strip() for h in rows[0]) != TRIALS_HEADER:
        raise DetectionModelError(f"{path}: first line must be the header {','.join(TRIALS_HEADER)}")
    d: list[float] = []
    a: list[float] = []
    arm: list[str] = []
    s: list[bool] = []
    for line_no, row in enumerate(rows[1:], start=2):
        if not row:
            continue
        if len(row) != 4:
            raise DetectionModelError(f"{path}:{line_no}: expected 4 fields, got {len(row)}")
        try:
            d.append(float(row[0]))
            a.append(float(row[1]))
            success = int(row[3])
        except ValueError:
            raise DetectionModelError(
                f"{path}:{line_no}: distance_m, direction_rad must be numbers, success 0 or 1"
            ) from None
        if success not in (0, 1):
            raise DetectionModelError(f"{path}:{line_no}: success must be 0 or 1, got {row[3]!r}")
        arm.append(row[2].strip())
        s.append(bool(success))
    try:
        return Trials(np.array(d), np.array(a), np.array(arm, dtype=object), np.array(s, dtype=bool))
    except DetectionModelError as error:
        raise DetectionModelError(f"{path}: {error}") from None


def save_trials(trials: Trials, path: str | Path) -> None:
    """Write trials as CSV (see ``load_trials``)."""
    with Path(path).open("w", encoding="utf-8", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(TRIALS_HEADER)
        for d, a, arm, s in zip(trials.distance_m, trials.direction_rad, trials.arm, trials.success):
            writer.writerow([f"{d:.4f}", f"{a:.6f}", arm, int(s)])


def synthetic_trials(
    rng: np.random.Generator,
    distances_m: np.ndarray | None = None,
    directions_rad: np.ndarray | None = None,
    trials_per_pose: int = 10,
    occlusion_center_deg: float = 112.5,
    occlusion_half_width_deg: float = 45.0,
) -> Trials:
    """SYNTHETIC stand-in for the calibration experiment (Sec. V-B, Fig. 4-5), not real data.

    The paper's grid: distances 0.1-1.4 m every 0.1 m, directions every 22.5 deg, ten trials
    each, both arms: 4480 trials. Right-arm success is likely (0.95) except in the sector
    where the gesturer's torso hides the arm, centred at ``occlusion_center_deg`` on its left
    (0.05 inside, a soft 8 deg edge); at 0.1 m the arm is partly out of the camera's view
    (success halved). The left arm is the mirror image. Replace with the observer's real
    dataset (``anchoring calibrate``) as soon as it exists.
    """
    distances_m = np.arange(1, 15) * 0.1 if distances_m is None else np.asarray(distances_m, float)
    directions_rad = np.deg2rad(np.arange(16) * 22.5) if directions_rad is None else np.asarray(directions_rad, float)
    d, a = np.meshgrid(distances_m, directions_rad, indexing="ij")
    d = np.repeat(d.ravel(), trials_per_pose)
    a = np.repeat(a.ravel(), trials_per_pose)
    parts: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = []
    for arm, sign in (("right", 1.0), ("left", -1.0)):
        off_deg = np.abs(np.rad2deg(wrap_angle_rad(np.asarray(sign * a - np.deg2rad(occlusion_center_deg)))))
        visible = 1.0 / (1.0 + np.exp(-(off_deg - occlusion_half_width_deg) / 8.0 * 4.0))
        p = 0.05 + 0.90 * visible
        p = np.where(d < 0.15, 0.5 * p, p)
        success = rng.random(d.size) < p
        parts.append((d, a, np.full(d.size, arm, dtype=object), success))
    return Trials(*(np.concatenate(x) for x in zip(*parts)), synthetic=True)


# ----------------------------------------------------------------------------- the GP


@dataclass(frozen=True)
class GpHyper:
    """Kernel and mean: length scales l_d (m) and l_alpha (chord units, ~rad for small angles),
    signal standard deviation of the latent function, constant prior mean of the latent."""

    length_distance_m: float
    length_direction: float
    signal_std: float
    mean: float


def _features(distance_m: np.ndarray, direction_rad: np.ndarray) -> np.ndarray:
    return np.stack([np.asarray(distance_m, float), np.cos(direction_rad), np.sin(direction_rad)], axis=-1)


def _kernel(xa: np.ndarray, xb: np.ndarray, hyper: GpHyper) -> np.ndarray:
    """SE-ARD kernel between feature rows (d, cos a, sin a); squared distances by one GEMM."""
    scale = np.array([1.0 / hyper.length_distance_m, 1.0 / hyper.length_direction, 1.0 / hyper.length_direction])
    a, b = xa * scale, xb * scale
    sq = (a**2).sum(axis=1)[:, None] + (b**2).sum(axis=1)[None, :] - 2.0 * (a @ b.T)
    return hyper.signal_std**2 * np.exp(-0.5 * np.maximum(sq, 0.0))


def _log_ratio(f: np.ndarray) -> np.ndarray:
    """log(phi(f) / Phi(f)), stable for very negative f."""
    return -0.5 * f**2 - 0.5 * math.log(2.0 * math.pi) - log_ndtr(f)


def _loglik_terms(f: np.ndarray, n: np.ndarray, k: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """Binomial-probit log likelihood, its gradient and the negative Hessian diagonal W."""
    r_pos = np.exp(_log_ratio(f))
    r_neg = np.exp(_log_ratio(-f))
    loglik = float(np.sum(k * log_ndtr(f) + (n - k) * log_ndtr(-f)))
    grad = k * r_pos - (n - k) * r_neg
    w = k * r_pos * (f + r_pos) + (n - k) * r_neg * (r_neg - f)
    return loglik, grad, np.maximum(w, 1e-12)


@dataclass(frozen=True)
class _Laplace:
    f_hat: np.ndarray
    grad: np.ndarray
    sqrt_w: np.ndarray
    chol: np.ndarray
    log_marginal: float


def _laplace(kernel: np.ndarray, n: np.ndarray, k: np.ndarray, mean: float) -> _Laplace:
    """Newton iterations for the posterior mode (Rasmussen & Williams Alg. 3.1, with a prior
    mean and binomial counts), with step halving so the objective never decreases."""
    size = len(n)
    f = np.full(size, mean)
    eye = np.eye(size)

    def psi(a: np.ndarray, f_: np.ndarray) -> float:
        return -0.5 * float(a @ (f_ - mean)) + _loglik_terms(f_, n, k)[0]

    a = np.zeros(size)
    value = psi(a, f)
    for _ in range(100):
        _, grad, w = _loglik_terms(f, n, k)
        sqrt_w = np.sqrt(w)
        chol = linalg.cholesky(eye + sqrt_w[:, None] * kernel * sqrt_w[None, :], lower=True)
        b = w * (f - mean) + grad
        a_new = b - sqrt_w * linalg.cho_solve((chol, True), sqrt_w * (kernel @ b))
        step = 1.0
        while True:
            a_try = a + step * (a_new - a)
            f_try = kernel @ a_try + mean
            value_try = psi(a_try, f_try)
            if value_try >= value - 1e-12 or step < 1e-4:
                break
            step *= 0.5
        converged = abs(value_try - value) < 1e-10 * max(1.0, abs(value))
        a, f, value = a_try, f_try, value_try
        if converged:
            break
    loglik, grad, w = _loglik_terms(f, n, k)
    sqrt_w = np.sqrt(w)
    chol = linalg.cholesky(eye + sqrt_w[:, None] * kernel * sqrt_w[None, :], lower=True)
    log_marginal = -0.5 * float(grad @ (f - mean)) + loglik - float(np.sum(np.log(np.diag(chol))))
    return _Laplace(f, grad, sqrt_w, chol, log_marginal)


@dataclass(frozen=True)
class DetectionGp:
    """A fitted GP for one arm: grouped training inputs (m, 2) = (distance_m, direction_rad),
    trial and success counts per input, hyperparameters, and the Laplace posterior.

    ``variance_matrix`` = W^1/2 B^-1 W^1/2 (m, m), precomputed so that a prediction is two
    matrix products: var = k** - k* M k*^T.
    """

    inputs: np.ndarray
    n_trials: np.ndarray
    n_success: np.ndarray
    hyper: GpHyper
    posterior: _Laplace
    variance_matrix: np.ndarray

    @classmethod
    def from_counts(
        cls, inputs: np.ndarray, n_trials: np.ndarray, n_success: np.ndarray, hyper: GpHyper
    ) -> DetectionGp:
        x = _features(inputs[:, 0], inputs[:, 1])
        posterior = _laplace(_kernel(x, x, hyper), n_trials.astype(float), n_success.astype(float), hyper.mean)
        inv_chol_w = linalg.solve_triangular(posterior.chol, np.diag(posterior.sqrt_w), lower=True)
        return cls(inputs, n_trials, n_success, hyper, posterior, inv_chol_w.T @ inv_chol_w)

    @classmethod
    def from_arrays(
        cls,
        inputs: np.ndarray,
        n_trials: np.ndarray,
        n_success: np.ndarray,
        hyper: GpHyper,
        arrays: dict[str, np.ndarray],
    ) -> DetectionGp:
        """The GP as ``from_counts`` fitted it and ``posterior_arrays`` kept it, table included."""
        posterior = _Laplace(
            arrays["f_hat"], arrays["grad"], arrays["sqrt_w"], arrays["chol"], float(arrays["log_marginal"])
        )
        gp = cls(inputs, n_trials, n_success, hyper, posterior, arrays["variance_matrix"])
        gp.__dict__["table"] = _table(arrays["table_values"])  # what the cached property would build
        return gp

    def posterior_arrays(self) -> dict[str, np.ndarray]:
        """What ``from_arrays`` needs besides the counts and hyperparameters."""
        return {
            "f_hat": self.posterior.f_hat,
            "grad": self.posterior.grad,
            "sqrt_w": self.posterior.sqrt_w,
            "chol": self.posterior.chol,
            "log_marginal": np.asarray(self.posterior.log_marginal),
            "variance_matrix": self.variance_matrix,
            "table_values": self.table.values,
        }

    @cached_property
    def table(self) -> RegularGridInterpolator:
        """P(D) tabulated on a polar grid (``TABLE_STEP_DISTANCE_M`` x ``TABLE_STEP_DIRECTION_DEG``
        up to ``TABLE_MAX_DISTANCE_M``), built on first use, bilinear in between. The planner
        uses it: like the paper's precomputed GP tables (Fig. 6), it makes a 1600-cell map a
        lookup instead of a GP prediction. Beyond the last distance the value is held."""
        d, a = np.meshgrid(*_table_axes(), indexing="ij")
        with threadpool_limits(limits=1, user_api="blas"):
            values = self.predict(d, a)
        return _table(values)

    def predict_tabulated(self, distance_m: np.ndarray, direction_rad: np.ndarray) -> np.ndarray:
        """Like ``predict`` through ``table``: within 0.02 of it (max 0.014 measured on the
        calibrated model, at the sharp edges of its failure regions; a test checks 0.02)."""
        distance_m, direction_rad = np.broadcast_arrays(np.asarray(distance_m, float), np.asarray(direction_rad, float))
        points = np.stack([np.clip(distance_m, 0.0, TABLE_MAX_DISTANCE_M), wrap_angle_rad(direction_rad)], axis=-1)
        return self.table(points.reshape(-1, 2)).reshape(distance_m.shape)

    def predict(self, distance_m: np.ndarray, direction_rad: np.ndarray) -> np.ndarray:
        """P(D = 1 | d, alpha) for arrays of any (matching) shape: the probit predictive
        Phi(mu / sqrt(1 + var)) of the Laplace posterior."""
        distance_m, direction_rad = np.broadcast_arrays(np.asarray(distance_m, float), np.asarray(direction_rad, float))
        shape = distance_m.shape
        xs = _features(distance_m.ravel(), direction_rad.ravel())
        x = _features(self.inputs[:, 0], self.inputs[:, 1])
        out = np.empty(xs.shape[0])
        for start in range(0, xs.shape[0], 4096):
            k_star = _kernel(xs[start : start + 4096], x, self.hyper)
            mu = self.hyper.mean + k_star @ self.posterior.grad
            var = np.maximum(
                self.hyper.signal_std**2 - np.einsum("ij,ij->i", k_star @ self.variance_matrix, k_star), 0.0
            )
            out[start : start + 4096] = ndtr(mu / np.sqrt(1.0 + var))
        return out.reshape(shape)


def _table_axes() -> tuple[np.ndarray, np.ndarray]:
    """The table's distances (m) and directions (rad)."""
    distances = np.arange(0.0, TABLE_MAX_DISTANCE_M + 1e-9, TABLE_STEP_DISTANCE_M)
    directions = np.deg2rad(np.arange(-180.0, 180.0 + 1e-9, TABLE_STEP_DIRECTION_DEG))
    return distances, directions


def _table(values: np.ndarray) -> RegularGridInterpolator:
    return RegularGridInterpolator(_table_axes(), values, method="linear")


def _group(
    distance_m: np.ndarray, direction_rad: np.ndarray, success: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Identical inputs (to 1 mm and 1 mrad) become one point with trial and success counts."""
    key = np.stack([np.round(distance_m, 3), np.round(wrap_angle_rad(direction_rad), 3)], axis=1)
    key[:, 1] = np.where(key[:, 1] <= -math.pi + 5e-4, math.pi, key[:, 1]) * 1.0
    inputs, inverse = np.unique(key, axis=0, return_inverse=True)
    inverse = inverse.ravel()
    n_trials = np.bincount(inverse, minlength=len(inputs))
    n_success = np.bincount(inverse, weights=success.astype(float), minlength=len(inputs))
    return inputs, n_trials, n_success.round().astype(np.int64)


def fit_gp(distance_m: np.ndarray, direction_rad: np.ndarray, success: np.ndarray) -> DetectionGp:
    """Fit one arm's GP: hyperparameters by maximizing the Laplace marginal likelihood."""
    inputs, n_trials, n_success = _group(
        np.asarray(distance_m, float), np.asarray(direction_rad, float), np.asarray(success, bool)
    )
    x = _features(inputs[:, 0], inputs[:, 1])
    n = n_trials.astype(float)
    k = n_success.astype(float)
    rate = (k.sum() + 0.5) / (n.sum() + 1.0)

    def unpack(theta: np.ndarray) -> GpHyper:
        return GpHyper(math.exp(theta[0]), math.exp(theta[1]), math.exp(theta[2]), float(theta[3]))

    def negative_log_marginal(theta: np.ndarray) -> float:
        hyper = unpack(theta)
        try:
            post = _laplace(_kernel(x, x, hyper), n, k, hyper.mean)
        except (linalg.LinAlgError, ValueError):
            return 1e12
        return -post.log_marginal

    theta0 = np.array([math.log(0.5), math.log(0.5), math.log(1.5), float(ndtr_inverse(rate))])
    bounds = [
        (math.log(0.03), math.log(20.0)),
        (math.log(0.05), math.log(4.0)),
        (math.log(0.1), math.log(20.0)),
        (-5.0, 5.0),
    ]
    # The matrices are small (a few hundred): multi-threaded BLAS only adds contention
    # (measured: 1.1 s single-threaded against 12 s with two threads on a busy 2-core machine).
    with threadpool_limits(limits=1, user_api="blas"):
        result = optimize.minimize(
            negative_log_marginal, theta0, method="L-BFGS-B", bounds=bounds, options={"maxiter": 200}
        )
    return DetectionGp.from_counts(inputs, n_trials, n_success, unpack(result.x))


def ndtr_inverse(p: float) -> float:
    from scipy.special import ndtri

    return float(ndtri(min(max(p, 1e-6), 1 - 1e-6)))


# ----------------------------------------------------------------------------- per-arm model


@dataclass(frozen=True)
class DetectionModel:
    """P(D | d, alpha) per arm. ``left`` is None when the left arm is the mirror image of the
    right (predictions use alpha -> -alpha). ``synthetic`` is True when trained on synthetic
    trials; ``source`` says where the training data came from."""

    right: DetectionGp
    left: DetectionGp | None = None
    synthetic: bool = False
    source: str = ""

    @property
    def mirrored(self) -> bool:
        return self.left is None

    def predict_success(
        self, distance_m: np.ndarray, direction_rad: np.ndarray, arm: Arm = "right", tabulated: bool = False
    ) -> np.ndarray:
        """Vectorized P(D = 1) for an observer at ``distance_m`` from the gesturer and view
        direction ``direction_rad`` (bearing of the observer in the gesturer's frame, CCW).
        ``tabulated=True`` interpolates the precomputed table (fast; what the planner uses)."""
        if arm not in ARMS:
            raise ValueError(f"arm must be 'left' or 'right', got {arm!r}")
        direction_rad = np.asarray(direction_rad, float)
        if arm == "left" and self.left is None:
            gp, direction_rad = self.right, -direction_rad
        else:
            gp = self.right if arm == "right" else self.left
        assert gp is not None
        return gp.predict_tabulated(distance_m, direction_rad) if tabulated else gp.predict(distance_m, direction_rad)


def fit_detection_model(trials: Trials, mirror: bool = True, source: str = "") -> DetectionModel:
    """Fit the per-arm detection model from trials.

    ``mirror=True``: left-arm trials are mirrored (alpha -> -alpha) into the right arm's frame,
    one GP is fit on all trials and the left arm uses it mirrored. ``mirror=False``: one GP
    per arm on that arm's trials (both arms must have trials).
    """
    if mirror:
        sign = np.where(trials.arm == "left", -1.0, 1.0)
        right = fit_gp(trials.distance_m, sign * trials.direction_rad, trials.success)
        return DetectionModel(right=right, left=None, synthetic=trials.synthetic, source=source)
    gps: dict[str, DetectionGp] = {}
    for arm in ARMS:
        part = trials.for_arm(arm) if (trials.arm == arm).any() else None
        if part is None:
            raise DetectionModelError(f"trials: no '{arm}' trials; fit with mirror=True instead")
        gps[arm] = fit_gp(part.distance_m, part.direction_rad, part.success)
    return DetectionModel(right=gps["right"], left=gps["left"], synthetic=trials.synthetic, source=source)


def _gp_to_json(gp: DetectionGp) -> dict[str, Any]:
    return {
        "inputs_distance_m_direction_rad": gp.inputs.round(6).tolist(),
        "n_trials": gp.n_trials.tolist(),
        "n_success": gp.n_success.tolist(),
        "hyper": {
            "length_distance_m": gp.hyper.length_distance_m,
            "length_direction": gp.hyper.length_direction,
            "signal_std": gp.hyper.signal_std,
            "mean": gp.hyper.mean,
        },
    }


def _gp_from_json(doc: dict[str, Any], arrays: dict[str, np.ndarray] | None = None) -> DetectionGp:
    """The GP of a model file's arm: from its kept posterior when given, else fitted (seconds)."""
    inputs = np.asarray(doc["inputs_distance_m_direction_rad"], dtype=float).reshape(-1, 2)
    n_trials = np.asarray(doc["n_trials"], dtype=np.int64)
    n_success = np.asarray(doc["n_success"], dtype=np.int64)
    hyper = GpHyper(**doc["hyper"])
    if arrays is not None:
        return DetectionGp.from_arrays(inputs, n_trials, n_success, hyper, arrays)
    return DetectionGp.from_counts(inputs, n_trials, n_success, hyper)


def posterior_path(model_path: str | Path) -> Path:
    """Where the posterior of ``model_path`` is kept: ``detection_model.posterior.npz``."""
    model_path = Path(model_path)
    return model_path.with_name(model_path.stem + POSTERIOR_SUFFIX)


def save_posterior(model: DetectionModel, model_path: str | Path) -> Path:
    """Keep the fitted posterior (and table) of the model written at ``model_path`` beside it,
    tied to that file's bytes: a model file changed later is fitted again, not read stale.
    ``model`` must be that file's model as ``load_detection_model`` fits it (the file rounds
    its inputs: a posterior of the unrounded model would not be the file's)."""
    model_path = Path(model_path)
    arrays: dict[str, np.ndarray] = {"model_sha256": np.asarray(_digest(model_path.read_bytes()))}
    for arm, gp in (("right", model.right), ("left", model.left)):
        if gp is not None:
            arrays |= {f"{arm}.{name}": value for name, value in gp.posterior_arrays().items()}
    path = posterior_path(model_path)
    np.savez_compressed(path, allow_pickle=False, **arrays)  # plain arrays only, as np.load reads them
    return path


def _digest(raw: bytes) -> str:
    return hashlib.sha256(raw).hexdigest()


def _kept_posterior(model_path: Path, raw: bytes) -> dict[str, np.ndarray] | None:
    """The kept posterior arrays of the model file with bytes ``raw``; None when there are none
    or they belong to other bytes (then the model is fitted, as it always could be)."""
    path = posterior_path(model_path)
    if not path.is_file():
        return None
    try:
        with np.load(path, allow_pickle=False) as kept:
            arrays = {name: kept[name] for name in kept.files}
    except (OSError, ValueError, zipfile.BadZipFile):
        return None
    return arrays if str(arrays.get("model_sha256", "")) == _digest(raw) else None


def _arm(arrays: dict[str, np.ndarray] | None, arm: str) -> dict[str, np.ndarray] | None:
    if arrays is None:
        return None
    prefix = f"{arm}."
    return {name.removeprefix(prefix): value for name, value in arrays.items() if name.startswith(prefix)} or None


def save_detection_model(model: DetectionModel, path: str | Path) -> None:
    """Write the model as JSON: training counts and hyperparameters (the posterior is
    recomputed on load in milliseconds)."""
    doc: dict[str, Any] = {
        "format": MODEL_FORMAT,
        "version": MODEL_VERSION,
        "synthetic": model.synthetic,
        "source": model.source,
        "likelihood": "binomial-probit (eq 11), Laplace approximation",
        "kernel": "SE-ARD over distance_m and (cos, sin) of direction_rad (eq 10)",
        "direction_convention": "bearing of the observer in the gesturer's frame, CCW, 0 = in front",
        "right": _gp_to_json(model.right),
        "left": "mirror_of_right" if model.left is None else _gp_to_json(model.left),
    }
    Path(path).write_text(json.dumps(doc, indent=1) + "\n", encoding="utf-8")
    # The posterior of what the file says (its inputs rounded), fitted from the file itself.
    posterior_path(path).unlink(missing_ok=True)
    save_posterior(load_detection_model(path), path)


def load_detection_model(path: str | Path) -> DetectionModel:
    """Read a model file written by ``save_detection_model``; clear errors otherwise. Its kept
    posterior (``save_posterior``) is read when it belongs to this file, else the GP is fitted."""
    path = Path(path)
    try:
        raw = path.read_bytes()
        doc = json.loads(raw.decode("utf-8"))
    except OSError as error:
        raise DetectionModelError(f"{path}: cannot read: {error.strerror}") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as error:
        raise DetectionModelError(f"{path}: not JSON: {error}") from None
    if not isinstance(doc, dict):
        raise DetectionModelError(f"{path}: not a detection model file (format must be {MODEL_FORMAT!r})")
    doc = cast("dict[str, Any]", doc)  # a JSON object: its keys are strings
    if doc.get("format") != MODEL_FORMAT:
        raise DetectionModelError(f"{path}: not a detection model file (format must be {MODEL_FORMAT!r})")
    if doc.get("version") != MODEL_VERSION:
        raise DetectionModelError(f"{path}: model file version {doc.get('version')!r}, this code reads {MODEL_VERSION}")
    try:
        kept = _kept_posterior(path, raw)
        right = _gp_from_json(doc["right"], _arm(kept, "right"))
        left = None if doc["left"] == "mirror_of_right" else _gp_from_json(doc["left"], _arm(kept, "left"))
    except (KeyError, TypeError, ValueError) as error:
        raise DetectionModelError(f"{path}: malformed model: {error!r}") from None
    return DetectionModel(
        right=right, left=left, synthetic=bool(doc.get("synthetic", False)), source=str(doc.get("source", ""))
    )


def shipped_model_path() -> Path:
    """The model file shipped with the package (synthetic until the calibration replaces it)."""
    return Path(__file__).with_name("data") / "detection_model.json"


def load_shipped_detection_model() -> DetectionModel:
    return load_detection_model(shipped_model_path())
