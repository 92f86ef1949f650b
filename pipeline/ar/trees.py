"""``[ar] model = "gb"``: window features (ar/features.py) and gradient-boosted trees.

scikit-learn's HistGradientBoostingClassifier fits the trees (its defaults, the feature +
gradient-boosting baseline of docs/activity_recognition.md); :class:`TreeNet` then holds them as
tensors, so the model file is weights like the LSTM's (``torch.load(weights_only=True)``, no
pickled estimator: loading a shared model never runs code) and predicts with torch alone.
"""

from __future__ import annotations

import numpy as np
import torch
from approach_rl.ar.features import window_features
from torch import nn

ABSENT_LOGIT = -30.0
"""Logit of a class the fit never saw (a fold whose training windows lack it): probability ~1e-13."""


class TreeNet(nn.Module):
    """Boosted regression trees over window features, one tree per class and iteration.

    Nodes are padded to ``nodes`` per tree; a window walks ``depth`` levels, and since a leaf
    (and padding) has itself as both children, it stays on the leaf it reaches. Logits: each
    class's baseline plus its trees' leaf values, as scikit-learn's ``decision_function``.
    """

    family = "gb"

    def __init__(self, trees: int, nodes: int, depth: int, n_classes: int, accelerometer: bool) -> None:
        super().__init__()
        self.depth, self.n_classes, self.accelerometer = depth, n_classes, accelerometer
        shape = (trees, nodes)
        for name, dtype in (("feature", torch.int64), ("left", torch.int64), ("right", torch.int64),
                            ("threshold", torch.float64), ("value", torch.float64),
                            ("nan_left", torch.bool)):
            self.register_buffer(name, torch.zeros(shape, dtype=dtype))
        self.register_buffer("tree_class", torch.zeros(trees, dtype=torch.int64))
        self.register_buffer("baseline", torch.zeros(n_classes, dtype=torch.float64))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.logits_of(window_features(x, self.accelerometer))

    def check(self, steps: int, per_step: int) -> None:
        """Refuse loaded trees whose indices point outside their arrays (a damaged or hand-made
        model file), so they fail here in one line rather than inside a prediction."""
        trees, nodes = self.feature.shape
        width = window_features(torch.zeros(0, steps, per_step), self.accelerometer).shape[1]
        for name, top in (("left", nodes), ("right", nodes), ("feature", width)):
            t = getattr(self, name)
            if t.numel() and (int(t.min()) < 0 or int(t.max()) >= top):
                raise ValueError(f"tree {name} indices outside 0..{top - 1}")
        if trees and (int(self.tree_class.min()) < 0 or int(self.tree_class.max()) >= self.n_classes):
            raise ValueError(f"tree classes outside 0..{self.n_classes - 1}")
        if not 0 <= self.depth <= nodes:
            raise ValueError(f"depth {self.depth} outside 0..{nodes}")

    def logits_of(self, F: torch.Tensor) -> torch.Tensor:
        n, trees = len(F), len(self.tree_class)
        tree = torch.arange(trees, device=F.device).expand(n, trees)
        node = torch.zeros((n, trees), dtype=torch.int64, device=F.device)
        for _ in range(self.depth):
            v = F.gather(1, self.feature[tree, node])
            left = (v <= self.threshold[tree, node]) | (v.isnan() & self.nan_left[tree, node])
            node = torch.where(left, self.left[tree, node], self.right[tree, node])
        per_class = torch.zeros((n, self.n_classes), dtype=torch.float64, device=F.device)
        per_class.index_add_(1, self.tree_class, self.value[tree, node])
        return (per_class + self.baseline).float()

    def arch(self) -> dict:
        trees, nodes = self.feature.shape
        return {"trees": trees, "nodes": nodes, "depth": self.depth, "accelerometer": self.accelerometer}


def from_sklearn(clf, n_classes: int, accelerometer: bool) -> TreeNet:
    """A :class:`TreeNet` predicting what fitted HistGradientBoostingClassifier ``clf`` would
    (its ``classes_`` a subset of ``range(n_classes)``)."""
    classes = np.asarray(clf.classes_, dtype=np.int64)
    per_iter = clf._predictors  # [iteration][tree of that iteration]
    # one tree an iteration for two classes: the logit of classes_[1] against classes_[0]
    tree_cls = classes[1:] if len(per_iter[0]) == 1 else classes
    flat = [(t.nodes, int(tree_cls[k])) for it in per_iter for k, t in enumerate(it)]
    nodes = max(len(n) for n, _ in flat)
    depth = max(int(n["depth"].max()) for n, _ in flat)
    net = TreeNet(len(flat), nodes, depth, n_classes, accelerometer)
    for i, (n, c) in enumerate(flat):
        m = len(n)
        idx = np.arange(nodes)
        # padding and leaves point to themselves
        left, right = idx.copy(), idx.copy()
        left[:m] = np.where(n["is_leaf"], idx[:m], n["left"])
        right[:m] = np.where(n["is_leaf"], idx[:m], n["right"])
        for name, col in (("feature", n["feature_idx"]), ("threshold", n["num_threshold"]),
                          ("value", n["value"]), ("nan_left", n["missing_go_to_left"].astype(bool))):
            getattr(net, name)[i, :m] = torch.as_tensor(np.asarray(col))
        net.left[i], net.right[i] = torch.as_tensor(left), torch.as_tensor(right)
        net.tree_class[i] = c
    base = np.full(n_classes, ABSENT_LOGIT)
    raw = np.asarray(clf._baseline_prediction, dtype=np.float64).ravel()
    if len(per_iter[0]) == 1:
        base[classes[0]], base[classes[1]] = 0.0, raw[0]
    else:
        base[classes] = raw
    net.baseline.copy_(torch.as_tensor(base))
    return net.eval()


def fit_trees(X: np.ndarray, y: np.ndarray, n_classes: int, *, accelerometer: bool, seed: int,
              iterations: int | None) -> tuple[TreeNet, dict[str, list[float]]]:
    """Fit on windows ``X`` (N, samples, values per sample): scikit-learn's defaults (100
    iterations; early stopping on its own 10% hold-out above 10,000 windows), or exactly
    ``iterations`` without early stopping. Returns the net and its per-iteration training
    log-loss and accuracy (``train_loss``, ``train_acc``: one entry per iteration fitted)."""
    from sklearn.ensemble import HistGradientBoostingClassifier

    F = window_features(torch.as_tensor(X), accelerometer).numpy()
    kw = {} if iterations is None else {"max_iter": iterations, "early_stopping": False}
    clf = HistGradientBoostingClassifier(random_state=seed, **kw).fit(F, y)
    own = np.searchsorted(clf.classes_, y)
    history: dict[str, list[float]] = {"train_loss": [], "train_acc": []}
    for p in clf.staged_predict_proba(F):
        history["train_loss"].append(float(-np.log(np.clip(p[np.arange(len(y)), own], 1e-15, None)).mean()))
        history["train_acc"].append(float((p.argmax(1) == own).mean()))
    return from_sklearn(clf, n_classes, accelerometer), history
