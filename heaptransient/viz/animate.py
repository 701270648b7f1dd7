"""Animations of a stored run: the profile u(z, t) evolving (or a section's u(y, z, t)), read from the run's HDF5.

Each frame shows, as in the paper's figures, the velocity profile with depth
downward, the steady closed form V(z) dashed beside it, the simulated yield depth
h(t) and the closed-form h, and the time and status (relaxing, steady, arrested,
accelerating). A second panel traces V_surf(t) and q(t) against their steady values
with a cursor at the frame's time. A cross-channel section (``model=section``) is shown
as the cross-section u(y, z) filling from rest (heat map on the colour scale of the last
state, with the last state's yield line h(y)) above the surface velocity V_surf(y) against
the 1-D column's closed form (:func:`animate_section`). A non-local run (``rheology=nonlocal``)
shows u(z, t) on linear and log-velocity axes (the creep tail growing below the static depth)
and its fluidity g(z, t), each beside the local law's steady reference, above V_surf(t), q(t)
and the surface shear rate γ̇(0)(t) (:func:`animate_fluidity`).

Animation reads the storage after the run: it never slows the solver. MP4 frames
(the blitted canvas's RGBA pixels) are piped to ffmpeg through the public
``imageio_ffmpeg.write_frames`` of the ``imageio-ffmpeg`` wheel (H.264, yuv420p);
where that is unavailable a GIF is written with Pillow.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from heaptransient.output.rundata import RunData, load_run

if TYPE_CHECKING:
    from matplotlib.artist import Artist
    from matplotlib.figure import Figure


def ffmpeg_path() -> str | None:
    """Path of the ffmpeg binary shipped by imageio-ffmpeg (None if it cannot be found)."""
    try:
        import imageio_ffmpeg

        return imageio_ffmpeg.get_ffmpeg_exe()
    except (ImportError, RuntimeError, OSError):
        return None


def frame_indices(times: np.ndarray, max_frames: int) -> np.ndarray:
    """At most ``max_frames`` stored states, evenly spaced in log t when storage is geometric."""
    n = len(times)
    if n <= max_frames:
        return np.arange(n)
    positive = times[times > 0]
    if positive.size > 2 and positive[-1] / positive[0] > 100:
        targets = np.concatenate([[times[0]], np.geomspace(positive[0], times[-1], max_frames - 1)])
    else:
        targets = np.linspace(times[0], times[-1], max_frames)
    picks = np.searchsorted(times, targets).clip(0, n - 1)
    return np.unique(np.append(picks, n - 1))


def _blit_frames(
    fig: Figure, frames: Iterable[int], draw: Callable[[int], None], animated: Iterable[Artist]
) -> Iterator[np.ndarray]:
    """Yield each frame's pixels (RGBA array): the static figure is rendered once, the moving artists blitted on it."""
    canvas: Any = fig.canvas  # an Agg canvas: it blits and has an RGBA buffer (FigureCanvasBase does neither)
    canvas.draw()
    background = canvas.copy_from_bbox(fig.bbox)
    for i in frames:
        canvas.restore_region(background)
        draw(i)
        for artist in animated:
            fig.draw_artist(artist)
        yield np.asarray(canvas.buffer_rgba())


def _even_frame(rgba: np.ndarray) -> np.ndarray:
    """The frame padded to even width and height (libx264's yuv420p halves both for chroma).

    An odd last row or column is repeated once, so the drawn pixels are kept as they
    are (no rescaling); a frame of even size is returned unchanged (no copy).
    """
    height, width = rgba.shape[:2]
    if height % 2 == 0 and width % 2 == 0:
        return rgba
    return np.pad(rgba, ((0, height % 2), (0, width % 2), (0, 0)), mode="edge")


def _write_mp4(path: str | Path, frames: Iterable[np.ndarray], fps: int) -> Path:
    """Pipe RGBA frames (arrays of one size) to ffmpeg as an H.264/yuv420p MP4 at ``path``.

    Uses the public generator ``imageio_ffmpeg.write_frames``; ``macro_block_size=1``
    keeps imageio from rescaling sizes that are not multiples of 16 (frames are
    padded to even sizes instead). The generator is closed in every case, which
    waits for ffmpeg to exit (no stray process); if writing fails or is interrupted
    the partial file is removed and the error raised.
    """
    import imageio_ffmpeg

    path = Path(path)
    writer = None
    size = (0, 0)  # (width, height), set with the first frame
    done = False
    try:
        for rgba in frames:
            rgba = _even_frame(np.asarray(rgba))
            if writer is None:
                size = (rgba.shape[1], rgba.shape[0])  # (width, height)
                writer = imageio_ffmpeg.write_frames(
                    str(path),
                    size,
                    fps=fps,
                    codec="libx264",
                    pix_fmt_in="rgba",
                    pix_fmt_out="yuv420p",
                    quality=None,  # libx264's default quality (crf 23), as before
                    macro_block_size=1,
                    ffmpeg_log_level="error",
                )
                writer.send(None)  # starts ffmpeg
            elif (rgba.shape[1], rgba.shape[0]) != size:
                raise ValueError(
                    f"frame size {rgba.shape[1]}x{rgba.shape[0]} differs from the first {size[0]}x{size[1]}"
                )
            writer.send(np.ascontiguousarray(rgba, dtype=np.uint8))
        if writer is None:
            raise ValueError("no frames to write")
        done = True
    finally:
        if writer is not None:
            writer.close()  # closes ffmpeg's stdin and waits for it to exit
        if not done:
            path.unlink(missing_ok=True)
    if not path.is_file() or path.stat().st_size == 0:
        raise RuntimeError(f"ffmpeg wrote no video to {path}")
    return path


def animate_run(
    source: str | Path | RunData,
    out: str | Path | None = None,
    *,
    fps: int = 20,
    max_frames: int = 150,
    fmt: str = "auto",
    dpi: int = 100,
) -> Path:
    """Write an animation of a run directory (or a :class:`RunData`); returns the file's path.

    ``fmt`` is ``"mp4"``, ``"gif"`` or ``"auto"`` (MP4 when ffmpeg is available).
    ``out`` defaults to ``RUN_DIR/animation.mp4`` (``.gif``).
    """
    from heaptransient.viz.plotting import _pyplot

    plt = _pyplot()
    data = source if isinstance(source, RunData) else load_run(source)
    ffmpeg = ffmpeg_path() if fmt in ("auto", "mp4") else None
    if fmt == "mp4" and ffmpeg is None:
        raise RuntimeError("MP4 needs the ffmpeg binary of imageio-ffmpeg (pip install imageio-ffmpeg); use fmt='gif'")
    use_mp4 = ffmpeg is not None
    if out is None:
        if isinstance(source, RunData):
            raise ValueError("out: give the output file when animating in-memory data")
        out = Path(source) / ("animation.mp4" if use_mp4 else "animation.gif")
    out = Path(out)
    if use_mp4 and out.suffix.lower() == ".gif":
        use_mp4 = False

    if data.y is not None:
        return animate_section(data, out, fps=fps, max_frames=max_frames, use_mp4=use_mp4, dpi=dpi)
    if data.g is not None:
        return animate_fluidity(data, out, fps=fps, max_frames=max_frames, use_mp4=use_mp4, dpi=dpi)
    frames = frame_indices(data.times, max_frames)
    z, u, t, d = data.z, data.u, data.times, data.diagnostics
    cf = data.closed_form
    from heaptransient.viz.plotting import _depth_limit, _finite, has_steady_state, scene_label

    fig, (ax, ax_t) = plt.subplots(1, 2, figsize=(8.0, 4.5), dpi=dpi, gridspec_kw={"width_ratios": [1.1, 1]})
    umax = max(float(np.max(u)), float(np.max(data.closed_form_u)) if data.closed_form_u is not None else 0.0)
    umax = umax if umax > 0 else 1.0
    if data.closed_form_u is not None:
        ax.plot(data.closed_form_u, z, "k--", lw=1.2, label="closed form (steady)")
    h_cf = _finite(cf.get("yield_depth")) if has_steady_state(data) else None  # above θ2 no steady h; a plane's is inf
    if h_cf is not None and h_cf > 0:
        ax.axhline(h_cf, color="k", ls=":", lw=1, label=f"closed-form h* = {h_cf:.4g}")
    (line,) = ax.plot(u[0], z, color="C0", lw=2, label="u(z, t)")
    h_line = ax.axhline(np.nan, color="C3", ls="-.", lw=1.2, label="yield depth h*(t)")
    ax.set_xlim(min(0.0, float(np.min(u))), 1.05 * umax)
    ax.set_ylim(_depth_limit(data), 0)
    ax.set_xlabel("u*  (velocity / √(gd))")
    ax.set_ylabel("z*  (depth / d)")
    ax.legend(fontsize=7, loc="lower right")
    label = ax.text(
        0.03,
        0.04,
        "",
        transform=ax.transAxes,
        fontsize=9,
        family="monospace",
        bbox=dict(boxstyle="round", fc="w", alpha=0.8),
    )
    ax.set_title(f"{data.name}\n{scene_label(data)}", fontsize=9)

    keep, cursor = _approach_panel(ax_t, data)
    fig.tight_layout()

    animated = (line, h_line, cursor, label)
    for artist in animated:
        artist.set_animated(True)

    def draw(i: int) -> None:
        line.set_xdata(u[i])
        h = d["h"][i] if "h" in d else np.nan
        h_line.set_ydata([h, h])
        cursor.set_xdata([max(t[i], t[keep][0]) if keep.any() else t[i]] * 2)
        label.set_text(f"t* = {t[i]:.4g}\nstatus: {data.status_at(t[i])}\nV_surf* = {d['v_surf'][i]:.4g}")

    return _save(fig, out, _blit_frames(fig, frames, draw, animated), fps, use_mp4)


def _approach_panel(ax_t: Any, data: RunData, series: tuple[str, ...] = ("v_surf", "q")) -> tuple[np.ndarray, Any]:
    """The time series ``series`` against their steady closed forms (else their maxima) and a cursor; ``(kept times, cursor)``.

    ``kept``: the stored times drawn (the positive ones on a log time axis).
    """
    from heaptransient.viz.plotting import _finite, _log_time, mark_events

    t, d, cf = data.times, data.diagnostics, data.closed_form
    keep = t > 0 if _log_time(t) else np.ones_like(t, dtype=bool)
    for n, key in enumerate(series):
        ref = _finite(cf.get(key))
        scale = ref if ref is not None and ref > 0 else max(1e-300, float(np.max(np.abs(d[key]))))
        ax_t.plot(
            t[keep],
            d[key][keep] / scale,
            color=f"C{n}",
            lw=1.5,
            label=f"{key} / {'steady' if scale == ref else 'max'} ({scale:.4g})",
        )
    ax_t.axhline(1.0, color="k", ls="--", lw=0.8)
    if _log_time(t):
        ax_t.set_xscale("log")
    mark_events(ax_t, data, log_t=_log_time(t))
    cursor = ax_t.axvline(t[keep][0] if keep.any() else t[0], color="C3", lw=1)
    ax_t.set_xlabel("t*  (time / √(d/g))")
    ax_t.set_ylabel("value / reference")
    ax_t.set_title("approach to the steady state", fontsize=10)
    ax_t.legend(fontsize=7, loc="upper left")
    return keep, cursor


def _save(fig: Figure, out: Path, frames: Iterable[np.ndarray], fps: int, use_mp4: bool) -> Path:
    """Write the frames as MP4 (ffmpeg) or GIF (Pillow) to ``out`` (suffix set to the format); closes ``fig``."""
    from heaptransient.viz.plotting import _pyplot

    plt = _pyplot()
    out.parent.mkdir(parents=True, exist_ok=True)
    try:
        if use_mp4:
            out = out.with_suffix(".mp4")
            _write_mp4(out, frames, fps)
        else:
            from PIL import Image

            out = out.with_suffix(".gif")
            images = [Image.fromarray(rgba).convert("P", palette=Image.Palette.ADAPTIVE) for rgba in frames]
            images[0].save(out, save_all=True, append_images=images[1:], duration=int(1000 / fps), loop=0)
    finally:
        plt.close(fig)
    return out


def animate_section(data: RunData, out: Path, *, fps: int, max_frames: int, use_mp4: bool, dpi: int) -> Path:
    """The animation of a section run (module docstring): u(y, z) filling from rest, and V_surf(y, t)."""
    from heaptransient.viz.plotting import _faces_of, _pyplot, column_label, draw_depth_lines, full_channel, scene_label

    plt = _pyplot()
    frames = frame_indices(data.times, max_frames)
    t, z = data.times, np.asarray(data.z, dtype=float)
    z_faces = np.asarray(data.z_faces, dtype=float) if data.z_faces is not None else _faces_of(z)
    y_faces, y, _ = full_channel(data, 0)
    states = [full_channel(data, i)[2] for i in range(len(t))]
    umax = max(float(np.max(states[-1])), 1e-300)
    fig, (ax_map, ax_v) = plt.subplots(2, 1, figsize=(6.0, 7.0), dpi=dpi, gridspec_kw={"height_ratios": [1.6, 1]})
    mesh = ax_map.pcolormesh(y_faces, z_faces, states[0].T, shading="flat", cmap="viridis", vmin=0.0, vmax=umax)
    fig.colorbar(mesh, ax=ax_map, label="u*  (velocity / √(gd))")
    ax_map.set_ylim(float(z_faces[-1]), 0.0)
    ax_map.set_xlabel("y*  (across the channel / d)")
    ax_map.set_ylabel("z*  (depth / d)")
    ax_map.set_title(f"{data.name}: the cross-section from rest\n{scene_label(data)}", fontsize=9)
    across: dict[str, Any] = data.summary.get("across") or {}
    draw_depth_lines(ax_map, data, across, y, ", last state")  # the run directory keeps h(y) of the last state only
    label = ax_map.text(
        0.03, 0.05, "", transform=ax_map.transAxes, fontsize=9, family="monospace",
        bbox=dict(boxstyle="round", fc="w", alpha=0.8),
    )  # fmt: skip
    v_column = data.closed_form.get("v_surf")
    if isinstance(v_column, (int, float)) and np.isfinite(v_column):
        ax_v.axhline(v_column, color="C3", ls="--", lw=1, label=f"{column_label(data)}: {v_column:.4g}")
    surface = np.array([state[:, 0] for state in states])  # the shallowest cell of each column across
    (v_line,) = ax_v.plot(y, surface[0], color="C0", lw=1.5, label="section V_surf(y, t)")
    ax_v.set_xlim(y_faces[0], y_faces[-1])
    ax_v.set_ylim(0.0, 1.1 * max(float(np.max(surface)), v_column if isinstance(v_column, (int, float)) else 0.0))
    ax_v.set_xlabel("y*")
    ax_v.set_ylabel("V_surf*  (shallowest cells)")
    ax_v.legend(fontsize=7, loc="lower center")
    fig.tight_layout()
    animated = (mesh, v_line, label)
    for artist in animated:
        artist.set_animated(True)

    def draw(i: int) -> None:
        mesh.set_array(states[i].T.ravel())
        v_line.set_ydata(surface[i])
        label.set_text(f"t* = {t[i]:.4g}\nstatus: {data.status_at(t[i])}")

    return _save(fig, out, _blit_frames(fig, frames, draw, animated), fps, use_mp4)


def animate_fluidity(data: RunData, out: Path, *, fps: int, max_frames: int, use_mp4: bool, dpi: int) -> Path:
    """The animation of a non-local run (module docstring): u(z, t) on linear and log axes, g(z, t), and the approach.

    The local law's closed form V(z) and its fluidity g_loc(μ(z), P)
    (:func:`heaptransient.viz.plotting.local_fluidity_profile`) are drawn dashed as the
    references the non-local profiles approach from rest; the static depth h(t) moves with
    the frames.
    """
    from heaptransient.viz.plotting import _depth_limit, _finite, _pyplot, local_fluidity_profile, scene_label

    plt = _pyplot()
    frames = frame_indices(data.times, max_frames)
    z, u, g, t, d = data.z, np.asarray(data.u), np.asarray(data.g), data.times, data.diagnostics
    fig, axes = plt.subplots(2, 2, figsize=(9.0, 7.5), dpi=dpi)
    (ax_u, ax_log), (ax_g, ax_t) = axes
    cf_u = data.closed_form_u
    umax = max(float(np.max(u)), float(np.max(cf_u)) if cf_u is not None else 0.0) or 1.0
    if cf_u is not None:
        ax_u.plot(cf_u, z, "k--", lw=1.2, label="local law's closed form (steady)")
        ax_log.plot(np.where(cf_u > 0, cf_u, np.nan), z, "k--", lw=1.2, label="local law V(z)")
    (line,) = ax_u.plot(u[0], z, color="C0", lw=2, label="non-local u(z, t)")
    (log_line,) = ax_log.plot(np.where(u[0] > 0, u[0], np.nan), z, color="C0", lw=2, label="non-local u(z, t)")
    h_line = ax_u.axhline(np.nan, color="C3", ls="-.", lw=1.2, label="static depth h*(t)")
    positive = u[u > 0]
    floor = max(float(np.min(positive)), 1e-14 * umax) if positive.size else 1e-14 * umax
    g_loc = local_fluidity_profile(data)
    if g_loc is not None:
        ax_g.plot(g_loc, z, "k--", lw=1.2, label="local law g_loc(μ(z), P)")
    (g_line,) = ax_g.plot(g[0], z, color="C2", lw=2, label="non-local g(z, t)")
    gmax = max(float(np.max(g)), float(np.nanmax(g_loc)) if g_loc is not None else 0.0) or 1.0
    depth = _depth_limit(data)
    for ax, xlabel in (
        (ax_u, "u*  (velocity / √(gd))"),
        (ax_log, "u*  (log scale: the creep tail)"),
        (ax_g, "g*  (fluidity / √(g/d))"),
    ):
        ax.set_ylim(depth, 0)
        ax.set_xlabel(xlabel)
        ax.set_ylabel("z*  (depth / d)")
        ax.legend(fontsize=7, loc="lower right" if ax is not ax_log else "upper left")
    ax_u.set_xlim(min(0.0, float(np.min(u))), 1.05 * umax)
    ax_log.set_xscale("log")
    ax_log.set_xlim(0.5 * floor, 2.0 * umax)
    ax_g.set_xlim(0.0, 1.05 * gmax)
    label = ax_u.text(
        0.03, 0.04, "", transform=ax_u.transAxes, fontsize=9, family="monospace",
        bbox=dict(boxstyle="round", fc="w", alpha=0.8),
    )  # fmt: skip
    ax_u.set_title(f"{data.name}: non-local, from rest\n{scene_label(data)}", fontsize=9)
    keep, cursor = _approach_panel(ax_t, data, ("v_surf", "q", "surface_shear_rate"))
    fig.tight_layout()
    animated = (line, log_line, h_line, g_line, cursor, label)
    for artist in animated:
        artist.set_animated(True)

    def draw(i: int) -> None:
        line.set_xdata(u[i])
        log_line.set_xdata(np.where(u[i] > 0, u[i], np.nan))
        g_line.set_xdata(g[i])
        h = _finite(d["h"][i]) if "h" in d else None
        h_line.set_ydata([np.nan if h is None or h <= 0 else h] * 2)
        cursor.set_xdata([max(t[i], t[keep][0]) if keep.any() else t[i]] * 2)
        label.set_text(
            f"t* = {t[i]:.4g}\nstatus: {data.status_at(t[i])}\nV_surf* = {d['v_surf'][i]:.4g}\n"
            f"γ̇(0)* = {d['surface_shear_rate'][i]:.4g}"
        )

    return _save(fig, out, _blit_frames(fig, frames, draw, animated), fps, use_mp4)
