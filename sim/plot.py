"""Bar chart of an experiment: execution time and re-syncs per condition, mean ± 95% CI (matplotlib, Agg)."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Union

from teleresync._io import atomic_path


def plot_experiment(result, path: Union[str, os.PathLike]) -> Path:
    """Write a two-panel bar chart (time [s], re-syncs with the optimal-cover lower bound) to ``path``.

    The image is written atomically (:func:`teleresync._io.atomic_path`: temp file in the same
    folder, then rename); the format follows the suffix (``.png``, ``.pdf``, ``.svg``).

    Raises:
        InputError: the folder of ``path`` does not exist (named as ``--plot``).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    with atomic_path(path, field="--plot", suffix=path.suffix or ".png") as tmp:
        s = result.summary()
        labels = ["aided" if c == "aided" else f"unaided\n({c})" for c in result.conditions]
        colors = ["#2a9d8f" if c == "aided" else "#e76f51" for c in result.conditions]
        fig, axes = plt.subplots(1, 2, figsize=(8.0, 3.6))
        try:
            for ax, metric, title in ((axes[0], "time_s", "execution time [s]"), (axes[1], "n_resyncs", "re-synchronizations")):
                means = [s[c][metric]["mean"] for c in result.conditions]
                cis = [s[c][metric]["ci95"] if s[c][metric]["ci95"] == s[c][metric]["ci95"] else 0.0 for c in result.conditions]
                ax.bar(range(len(means)), means, yerr=cis, color=colors, capsize=6)
                ax.set_xticks(range(len(means)), labels)
                ax.set_title(title)
                ax.grid(axis="y", alpha=0.3)
            axes[1].axhline(result.lower_bound, color="k", ls="--", lw=1, label=f"optimal cover ({result.lower_bound})")
            axes[1].legend(loc="lower right", fontsize=8)
            fig.suptitle(
                f"{result.scene}: {result.n_operators} simulated operators, S_t = {result.translation_scale:g}, {result.device} (mean ± 95% CI)",
                fontsize=9,
            )
            fig.tight_layout()
            fig.savefig(tmp, dpi=120)
        finally:
            plt.close(fig)
    return path
