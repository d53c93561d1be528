"""The figures: one x/y/z error-over-time PNG per joint (the paper's Fig. 4) and a 3-D overlay
of the trajectories in the OptiTrack frame (matplotlib, Agg, without pyplot)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from arm_tracking.evaluation.outputs.base import FileEntry
from arm_tracking.evaluation.pipeline import EvaluationResult

# what drawing needs (~0.5 s of imports: a forked child loads them while the bag is read)
FIGURE_MODULES = ('matplotlib.figure', 'matplotlib.backends.backend_agg', 'mpl_toolkits.mplot3d')
TICKS_AHEAD = 8  # per axis: what its locator gives for these figures (AutoLocator, 5 bins)
PLOT_MAX_POINTS = 3000  # per line: a 720-pixel-wide figure shows no more; Agg time grows


class Plots:
    name = 'plots'
    description = 'error over time per joint, 3-D trajectories'
    order = 3
    is_plot = True

    def __init__(self) -> None:
        self._blank: Figures | None = None  # made by prepare, drawn by the next write

    def prepare(self) -> None:
        """Imports matplotlib and builds the empty figures (axes, labels, grids): a forked
        child does this while the bag is read, so only the data is left to draw."""
        import importlib

        for module in FIGURE_MODULES:
            importlib.import_module(module)
        self._blank = Figures.build()

    def shrink(self, result: EvaluationResult) -> EvaluationResult:
        """Every joint's samples at the plots' resolution (what the figures show)."""
        joints = {}
        for joint, r in result.joints.items():
            s = _decimate(r.t_s.shape[0])
            joints[joint] = replace(
                r,
                t_s=r.t_s[s],
                estimate_m=r.estimate_m[s],
                estimate_arm_base_m=r.estimate_arm_base_m[s],
                reference_m=r.reference_m[s],
                scored=r.scored[s],
            )
        return replace(result, joints=joints)

    def files(self, result: EvaluationResult) -> list[FileEntry]:
        return [(name, 'figure') for name in figure_names(result)]

    def write(self, result: EvaluationResult, out_dir: Path, folder: Sequence[FileEntry]) -> None:
        figures, self._blank = self._blank, None
        write_plots(result, out_dir, figures)


WRITER = Plots()


def figure_names(result: EvaluationResult) -> list[str]:
    return [f'error_{joint}.png' for joint in result.joints] + ['trajectories_3d.png']


def _decimate(n: int) -> slice:
    return slice(None, None, max(1, int(np.ceil(n / PLOT_MAX_POINTS))))


@dataclass
class Figures:
    """The two figures before any data: the x/y/z error axes (one figure, redrawn per joint)
    and the 3-D axes, with their labels, grids and empty lines."""

    error: Any  # matplotlib Figure
    error_axes: list[Any]
    scored_lines: list[Any]
    held_out_lines: list[Any]
    title: Any
    trajectories: Any
    trajectory_axes: Any

    @staticmethod
    def build() -> Figures:
        # Figures without pyplot (its import alone is ~0.4 s, and no GUI state is wanted here).
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
        from matplotlib.ticker import MaxNLocator

        def figure(**kwargs: Any) -> Figure:
            fig = Figure(dpi=80, **kwargs)
            FigureCanvasAgg(fig)
            return fig

        error = figure(figsize=(9, 6.5))
        axes = list(error.subplots(3, 1, sharex=True))
        error.subplots_adjust(left=0.09, right=0.98, top=0.93, bottom=0.08, hspace=0.12)
        scored_lines, held_out_lines = [], []
        for axis, (ax, label) in enumerate(zip(axes, 'xyz', strict=True)):
            (line,) = ax.plot([], [], lw=0.6, color=f'C{axis}')
            (held,) = ax.plot([], [], lw=0.6, color='0.6', label='fit window (not scored)')
            scored_lines.append(line)
            held_out_lines.append(held)
            ax.set_ylabel(f'e{label} [mm]')
            ax.grid(True, alpha=0.3)
            ax.yaxis.set_major_locator(MaxNLocator(nbins=5))
        axes[-1].set_xlabel('time since start [s]')
        title = error.suptitle('', fontsize=10)
        trajectories = figure(figsize=(8, 7))
        ax3 = trajectories.add_subplot(projection='3d')
        ax3.set_xlabel('x [m]')
        ax3.set_ylabel('y [m]')
        ax3.set_zlabel('z [m]')
        # the tick objects a draw would make (a third of the drawing's time), made ahead: a
        # draw uses as many as the locator gives, the rest stay hidden
        for ax in axes:
            ax.xaxis.get_major_ticks(TICKS_AHEAD)
            ax.yaxis.get_major_ticks(TICKS_AHEAD)
        for axis in (ax3.xaxis, ax3.yaxis, ax3.zaxis):
            axis.get_major_ticks(TICKS_AHEAD)
        return Figures(error, axes, scored_lines, held_out_lines, title, trajectories, ax3)


def write_plots(
    result: EvaluationResult, out_dir: Path, figures: Figures | None = None
) -> list[str]:
    """One x/y/z error-over-time figure per joint (the paper's Fig. 4) and a 3-D overlay.

    The joints share one figure whose lines, limits and title are updated between saves:
    building axes and their ticks is most of matplotlib's time here, drawing the lines little.
    ``figures``: blank ones made ahead (``Plots.prepare``), else made here. PNGs are written
    with fast zlib settings (a figure is a few hundred kB either way).
    """
    f = figures if figures is not None else Figures.build()

    def save(fig: Any, name: str) -> None:
        fig.savefig(out_dir / name, dpi='figure', pil_kwargs={'compress_level': 1})

    t0 = min((float(r.t_s[0]) for r in result.joints.values() if r.t_s.shape[0]), default=0.0)
    origin = result.metrics.get('relative_to', 'none')
    suffix = '' if origin == 'none' else f' - {origin}'  # shoulder-relative: the vectors
    for joint, r in result.joints.items():
        s = _decimate(r.t_s.shape[0])
        e = (r.estimate_m[s] - r.reference_m[s]) * 1000.0
        t = r.t_s[s] - t0
        scored = r.scored[s]
        for axis, ax in enumerate(f.error_axes):
            f.scored_lines[axis].set_data(t, np.where(scored, e[:, axis], np.nan))
            held_out = not np.all(scored)
            f.held_out_lines[axis].set_data(t, np.where(scored, np.nan, e[:, axis]))
            f.held_out_lines[axis].set_visible(held_out)
            legend = ax.get_legend()
            if held_out and legend is None:
                ax.legend(handles=[f.held_out_lines[axis]], loc='upper right', fontsize=8)
            elif not held_out and legend is not None:
                legend.remove()
            ax.relim(visible_only=True)
            ax.autoscale_view()
        m = result.metrics['joints'][joint]['rmse']
        f.title.set_text(
            f'{joint}{suffix}: error estimate - OptiTrack (OptiTrack frame); RMSE x/y/z '
            f'{m["x"] * 1e3:.1f}/{m["y"] * 1e3:.1f}/{m["z"] * 1e3:.1f} mm'
        )
        save(f.error, f'error_{joint}.png')

    ax = f.trajectory_axes
    for k, (joint, r) in enumerate(result.joints.items()):
        s = _decimate(r.t_s.shape[0] * 3)
        ax.plot(*r.reference_m[s].T, lw=0.8, color=f'C{k}', label=f'{joint}{suffix} OptiTrack')
        ax.plot(
            *r.estimate_m[s].T,
            lw=0.8,
            ls='--',
            color=f'C{k}',
            alpha=0.7,
            label=f'{joint}{suffix} IMU (aligned)',
        )
    what = 'joint trajectories' if origin == 'none' else f'joint{suffix} vectors'
    ax.set_title(f'{what} in the OptiTrack frame')
    ax.legend(fontsize=8)
    save(f.trajectories, 'trajectories_3d.png')
    return figure_names(result)
