"""Bar chart of an experiment: execution time and re-syncs per condition, mean ± 95% CI (matplotlib, Agg)."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Union

from teleresync.errors import InputError


def plot_experiment(result, path: Union[str, os.PathLike]) -> Path:
    """Write a two-panel bar chart (time [s], re-syncs with the optimal-cover lower bound) to ``path``.

    The image is written atomically (temp file in the same folder, then ``os.replace``);
    the format follows the suffix (``.png``, ``.pdf``, ``.svg``).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise InputError(f"--plot: folder {str(folder)!r} does not exist")
    s = result.summary()
    labels = ["aided" if c == "aided" else f"unaided\n({c})" for c in result.conditions]
    colors = ["#2a9d8f" if c == "aided" else "#e76f51" for c in result.conditions]
    fig, axes = plt.subplots(1, 2, figsize=(8.0, 3.6))
    for ax, metric, title in ((axes[0], "time_s", "execution time [s]"), (axes[1], "n_resyncs", "re-synchronizations")):
        means = [s[c][metric]["mean"] for c in result.conditions]
        cis = [s[c][metric]["ci95"] if s[c][metric]["ci95"] == s[c][metric]["ci95"] else 0.0 for c in result.conditions]
        ax.bar(range(len(means)), means, yerr=cis, color=colors, capsize=6)
        ax.set_xticks(range(len(means)), labels)
        ax.set_title(title)
        ax.grid(axis="y", alpha=0.3)
    axes[1].axhline(result.lower_bound, color="k", ls="--", lw=1, label=f"optimal cover ({result.lower_bound})")
    axes[1].legend(loc="lower right", fontsize=8)
    fig.suptitle(f"{result.scene}: {result.n_operators} simulated operators, S_t = {result.translation_scale:g}, {result.device} (mean ± 95% CI)", fontsize=9)
    fig.tight_layout()
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=path.suffix or ".png", dir=folder)
    os.close(fd)
    try:
        fig.savefig(tmp, dpi=120)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    finally:
        plt.close(fig)
    return path
