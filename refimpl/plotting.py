"""Figures for the book and the chapters: tangent fields, singularities and convergence plots.

One module draws every picture of the chapters, so that a reader meets one visual language:

* **Fields** (:func:`draw_fields`) are drawn by *surface line integral convolution* (LIC,
  Cabral and Leedom 1993, in the screen-space form of Laramee et al. 2004 that VTK implements
  as ``vtkSurfaceLICInterface``), the rendering the notes use for Fig. 3. An ``n``-direction
  field (``n > 1``) is drawn as the geometric mean of the LIC images of its line directions,
  so that every branch shows and no branch cut does. Arrows (:func:`draw_arrows`) are for
  figures where a few vectors are the point.
* **Singularities** are spheres coloured by their index with one palette
  (:func:`index_color`): positive indices warm (orange to dark red as ``|index|`` grows),
  negative cool (light to dark blue). Every figure that marks singularities carries the same
  legend.
* **Strokes** (polylines) are drawn as dark green tubes, **constraint faces** tinted green.
* **Scalar fields** get a colour bar.
* The **camera** looks along the mesh's axis of least extent (its smallest principal axis),
  so the view shows the largest silhouette, and keeps the file's ``+y`` (or ``+z`` when the
  view is along ``y``) pointing up, so that models stored upright stay upright.
* **Convergence studies** (:func:`convergence_plot`) are log-log plots with the fitted slope,
  the theoretical slope drawn as a reference triangle, labelled axes and tick labels at the
  measured mesh sizes.

Pictures are written as PNG files into ``$REFIMPL_FIGURES`` (default ``./figures``); the book
build shows every picture a cell writes there under that cell. Rendering is off screen
(pyvista on VTK's EGL window: no X server is needed or probed).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

# VTK otherwise tries an X11 window first and prints a "bad X server connection" warning
# before falling back; it reads this variable when a render window is created.
os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")

__all__ = ["figures_dir", "index_color", "index_label", "upright_view", "render_field", "draw_fields",
           "draw_arrows", "fitted_rate", "convergence_plot", "singularities_at"]

STROKE_COLOR = "#1b7837"
CONSTRAINT_COLOR = "#a6dba0"
SURFACE_COLOR = "#f2f2f2"


def figures_dir() -> Path:
    """The folder pictures go to: ``$REFIMPL_FIGURES``, default ``./figures`` (created)."""
    out = Path(os.environ.get("REFIMPL_FIGURES", "figures"))
    out.mkdir(parents=True, exist_ok=True)
    return out


# ----------------------------------------------------------------------------------------------
# Singularity palette
# ----------------------------------------------------------------------------------------------

def index_color(index: float) -> tuple[float, float, float]:
    """RGB colour of a singularity of this index, the same in every figure.

    Warm (Oranges/Reds) for positive, cool (Blues) for negative indices; the shade darkens
    with ``|index|`` on a log scale from 1/8 (lightest) to 2 (darkest). Index 0 is grey.
    """
    import matplotlib

    q = float(index)
    if abs(q) < 1e-12:
        return (0.5, 0.5, 0.5)
    t = float(np.clip((np.log2(abs(q)) + 3.0) / 4.0, 0.0, 1.0))
    cmap = matplotlib.colormaps["OrRd" if q > 0 else "Blues"]
    return tuple(float(c) for c in cmap(0.45 + 0.5 * t)[:3])


def index_label(index: float) -> str:
    """'+1/4', '−1/2', '+1', ... for a legend."""
    from fractions import Fraction

    fr = Fraction(float(index)).limit_denominator(12)
    sign = "+" if fr > 0 else "−" if fr < 0 else ""
    fr = abs(fr)
    return sign + (f"{fr.numerator}" if fr.denominator == 1 else f"{fr.numerator}/{fr.denominator}")


def singularities_at(mesh, indices: dict, on: str = "vertex") -> tuple[np.ndarray, np.ndarray]:
    """(positions (k, 3), indices (k,)) of singularities given as ``{element: index}``.

    ``on`` is ``"vertex"`` (positions are the vertices) or ``"face"`` (face centroids).
    """
    keys = np.fromiter((int(k) for k in indices), dtype=np.int64, count=len(indices))
    vals = np.fromiter((float(indices[k]) for k in indices), dtype=float, count=len(indices))
    V = np.asarray(mesh.V, dtype=float)
    if on == "vertex":
        pos = V[keys]
    elif on == "face":
        pos = V[np.asarray(mesh.F)[keys]].mean(axis=1)
    else:
        raise ValueError(f"singularities_at: on must be 'vertex' or 'face', not {on!r}")
    return pos.reshape(-1, 3), vals


# ----------------------------------------------------------------------------------------------
# Camera
# ----------------------------------------------------------------------------------------------

def upright_view(V: np.ndarray, elevation_deg: float = 15.0, azimuth_deg: float = 20.0):
    """pyvista camera position ``[eye, focus, up]`` for the vertex array ``V``.

    The view direction is the smallest principal axis of the vertices (the largest silhouette),
    turned by ``azimuth_deg`` about the up axis and raised by ``elevation_deg``, so surfaces read
    as three-dimensional. Up is the file's ``+y`` projected orthogonally to the view, or ``+z``
    when the view is within 25° of ``y``: meshes are conventionally stored upright in ``y``.
    """
    V = np.asarray(V, dtype=float)
    centre = 0.5 * (V.max(axis=0) + V.min(axis=0))
    _, _, vt = np.linalg.svd(V - V.mean(axis=0), full_matrices=False)
    view = vt[2] / np.linalg.norm(vt[2])
    world_up = np.array([0.0, 1.0, 0.0]) if abs(view[1]) < np.cos(np.radians(25)) else np.array([0.0, 0.0, 1.0])
    up = world_up - (world_up @ view) * view
    up /= np.linalg.norm(up)
    # The camera sits on the side of the view axis where the file's +x (or +z) lies, so that a
    # model's "front" in its file is the side shown.
    ref = np.array([0.0, 0.0, 1.0]) if abs(view[2]) > 0.3 else np.array([1.0, 0.0, 0.0])
    if view @ ref < 0:
        view = -view
    side = np.cross(up, view)
    a, e = np.radians(azimuth_deg), np.radians(elevation_deg)
    d = np.cos(a) * view + np.sin(a) * side
    d = np.cos(e) * d + np.sin(e) * up
    up2 = up - (up @ d) * d
    up2 /= np.linalg.norm(up2)
    radius = 0.5 * np.linalg.norm(V.max(axis=0) - V.min(axis=0))
    eye = centre + d * radius * 3.6
    return [tuple(eye), tuple(centre), tuple(up2)]


# ----------------------------------------------------------------------------------------------
# Fields
# ----------------------------------------------------------------------------------------------

def _faces_pv(F: np.ndarray) -> np.ndarray:
    return np.hstack([np.full((len(F), 1), 3), F]).ravel()


def _comb(vectors: np.ndarray, normals: np.ndarray, n: int, edges: np.ndarray) -> np.ndarray:
    """One vector of each n-direction per node, chosen so that neighbours agree.

    ``vectors`` (k, 3) holds one of the n directions per node (tangent to ``normals``);
    ``edges`` (m, 2) are node adjacencies. Breadth-first from a root per connected component,
    each node takes the rotation by 2πj/n closest to its parent's choice; the nodes of one
    breadth-first level are decided together, so the loop runs over levels, not nodes.
    """
    import scipy.sparse as sp
    from scipy.sparse.csgraph import breadth_first_order, connected_components, shortest_path

    k = len(vectors)
    if n == 1 or k == 0:
        return vectors
    A = sp.coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(k, k)).tocsr()
    A = A + A.T
    ncomp, label = connected_components(A, directed=False)
    pred = np.full(k, -1)
    depth = np.zeros(k, dtype=np.int64)
    for c in range(ncomp):
        root = int(np.flatnonzero(label == c)[0])
        order, p = breadth_first_order(A, root, directed=False, return_predecessors=True)
        pred[order[1:]] = p[order[1:]]
        dist = shortest_path(A, directed=False, unweighted=True, indices=root)
        depth[order] = dist[order].astype(np.int64)
    perp = np.cross(normals, vectors)
    out = vectors.copy()
    angles = 2 * np.pi * np.arange(n) / n
    for lev in range(1, int(depth.max()) + 1):
        nodes = np.flatnonzero(depth == lev)
        ref = out[pred[nodes]]
        cand = (np.cos(angles)[None, :, None] * vectors[nodes, None, :]
                + np.sin(angles)[None, :, None] * perp[nodes, None, :])
        best = np.argmax(np.einsum("kjc,kc->kj", cand, ref), axis=1)
        out[nodes] = cand[np.arange(len(nodes)), best]
    return out


def _align_corners(vec: np.ndarray, normals: np.ndarray, F: np.ndarray, n: int):
    """Per-corner copies (3|F|, 3) of vertex directions, each face's corners on one branch."""
    cv, cn = vec[F], normals[F]                                    # (nF, 3, 3)
    perp = np.cross(cn, cv)
    ang = 2 * np.pi * np.arange(n) / n
    cand = np.cos(ang)[None, None, :, None] * cv[:, :, None, :] + np.sin(ang)[None, None, :, None] * perp[:, :, None, :]
    best = np.argmax(np.einsum("fkjc,fc->fkj", cand, cv[:, 0]), axis=2)   # closest to corner 0
    out = np.take_along_axis(cand, best[:, :, None, None], axis=2)[:, :, 0]
    return out.reshape(-1, 3), cn.reshape(-1, 3)


def _lic_image(surf, vec_name: str, camera, size, color_rgb, scalars=None, cmap=None, clim=None,
               extras=()) -> np.ndarray:
    import pyvista as pv
    from vtkmodules.vtkRenderingLICOpenGL2 import vtkCompositeSurfaceLICMapper

    p = pv.Plotter(off_screen=True, window_size=size)
    p.set_background("white")
    mapper = vtkCompositeSurfaceLICMapper()
    mapper.SetInputDataObject(surf)
    mapper.SetInputArrayToProcess(0, 0, 0, 0, vec_name)
    lic = mapper.GetLICInterface()
    lic.SetNumberOfSteps(30)
    lic.SetStepSize(0.4)
    lic.SetNormalizeVectors(1)
    lic.SetEnhancedLIC(1)
    lic.SetEnhanceContrast(3)           # contrast stretch of the LIC and the colour
    lic.SetLowLICContrastEnhancementFactor(0.0)
    lic.SetHighLICContrastEnhancementFactor(0.0)
    lic.SetAntiAlias(1)
    lic.SetColorMode(1)                 # multiply the LIC into the surface colour
    lic.SetLICIntensity(0.9)
    lic.SetNoiseTextureSize(200)
    lic.SetNoiseGrainSize(2)
    if scalars is not None:
        import vtk
        from vtkmodules.util.numpy_support import numpy_to_vtk

        lut = vtk.vtkLookupTable()
        cols = cmap(np.linspace(0, 1, 256))
        lut.SetNumberOfTableValues(256)
        for i, c in enumerate(cols):
            lut.SetTableValue(i, *c)
        lut.SetRange(*clim)
        lut.Build()
        mapper.SetLookupTable(lut)
        mapper.SetScalarRange(*clim)
        mapper.SetScalarModeToUsePointFieldData() if scalars == "point" else mapper.SetScalarModeToUseCellFieldData()
        mapper.SelectColorArray("scalar")
        mapper.ScalarVisibilityOn()
        del numpy_to_vtk
    else:
        mapper.ScalarVisibilityOff()
    import vtk

    actor = vtk.vtkActor()
    actor.SetMapper(mapper)
    actor.GetProperty().SetColor(*color_rgb)
    actor.GetProperty().SetAmbient(0.35)
    actor.GetProperty().SetDiffuse(0.7)
    actor.GetProperty().SetSpecular(0.0)
    p.renderer.AddActor(actor)
    for add in extras:
        add(p)
    p.camera_position = camera
    p.reset_camera_clipping_range()
    img = p.screenshot(None, return_img=True)
    p.close()
    return np.asarray(img, dtype=float) / 255.0


def render_field(mesh, field=None, *, n: int = 1, singularities=None, strokes=(), faces=None,
                 scalars=None, cmap="viridis", clim=None, camera=None, size=(480, 420),
                 sphere_radius=None) -> np.ndarray:
    """RGB image (H, W, 3) in [0, 1] of one field on ``mesh``, drawn by surface LIC.

    ``field``: (|F|, 3) vectors per face (drawn constant per face, as the face-based
    representation is) or (|V|, 3) per vertex (interpolated linearly), ambient coordinates,
    tangent; ``None`` draws the bare surface. ``n``: the field is one direction of an
    n-direction field (the others are its rotations by 2πk/n about the normal).
    ``singularities``: ``(positions (k, 3), indices (k,))`` drawn as spheres in
    :func:`index_color`. ``strokes``: polylines (each (p, 3)). ``faces``: indices of
    constraint faces, tinted. ``scalars``: (|F|,) or (|V|,) values shown in colour under the
    LIC (``cmap``, ``clim``; :func:`draw_fields` adds the colour bar).
    """
    import matplotlib
    import pyvista as pv

    V = np.asarray(mesh.V, dtype=float)
    F = np.asarray(mesh.F)
    camera = camera or upright_view(V)
    diag = float(np.linalg.norm(V.max(axis=0) - V.min(axis=0)))
    rad = sphere_radius or 0.018 * diag
    extras = []
    if singularities is not None and len(singularities[0]):
        pos, idx = singularities

        def add_sing(p, pos=np.asarray(pos, float), idx=np.asarray(idx, float)):
            for x, q in zip(pos, idx):
                p.add_mesh(pv.Sphere(radius=rad, center=x, theta_resolution=16, phi_resolution=16),
                           color=index_color(q), smooth_shading=True, ambient=0.3)
        extras.append(add_sing)
    for s in strokes:
        def add_stroke(p, s=np.asarray(s, float)):
            p.add_mesh(pv.Spline(s, max(2 * len(s), 20)).tube(radius=0.35 * rad), color=STROKE_COLOR,
                       smooth_shading=True)
            p.add_mesh(pv.Sphere(radius=0.7 * rad, center=s[-1]), color=STROKE_COLOR)
        extras.append(add_stroke)

    # Faces are drawn with their own three corners, so per-face data stays constant per face.
    nF = len(F)
    per_face = field is None or len(field) == nF and not (len(field) == len(V) and nF != len(V))
    if field is not None and len(field) not in (nF, len(V)):
        raise ValueError(f"render_field: field has {len(field)} rows; expected |F| = {nF} or |V| = {len(V)}")
    if per_face:
        pts = V[F].reshape(-1, 3)
        surf = pv.PolyData(pts, _faces_pv(np.arange(3 * nF).reshape(-1, 3)))
        normals = np.asarray(mesh.face_normals, dtype=float)
    else:
        surf = pv.PolyData(V, _faces_pv(F))
        surf = surf.compute_normals(cell_normals=False, split_vertices=False, auto_orient_normals=False)
        normals = np.asarray(surf.point_data["Normals"], dtype=float)
    color = SURFACE_COLOR
    kind = None
    if faces is not None:
        tint = np.zeros(nF)
        tint[np.asarray(faces, dtype=np.int64)] = 1.0
        if scalars is None:
            scalars, cmap, clim = tint, matplotlib.colors.ListedColormap([SURFACE_COLOR, CONSTRAINT_COLOR]), (0, 1)
    if scalars is not None:
        sc = np.asarray(scalars, dtype=float)
        cm = matplotlib.colormaps[cmap] if isinstance(cmap, str) else cmap
        clim = clim or (float(np.nanmin(sc)), float(np.nanmax(sc)))
        if len(sc) == nF:
            surf.cell_data["scalar"] = sc
            kind = "cell"
        else:
            if per_face:
                sc = sc[F].reshape(-1)
            surf.point_data["scalar"] = sc
            kind = "point"
    else:
        cm = None
    if field is None:
        import vtk  # noqa: F401

        p = pv.Plotter(off_screen=True, window_size=size)
        p.set_background("white")
        if kind:
            p.add_mesh(surf, scalars="scalar", cmap=cm, clim=clim, show_scalar_bar=False, show_edges=False)
        else:
            p.add_mesh(surf, color=color)
        for add in extras:
            add(p)
        p.camera_position = camera
        img = np.asarray(p.screenshot(None, return_img=True), dtype=float) / 255.0
        p.close()
        return img
    vec = np.asarray(field, dtype=float)
    vec = vec - np.einsum("kc,kc->k", vec, normals)[:, None] * normals
    if per_face:
        graph = np.asarray(mesh.edge_faces)
        graph = graph[(graph >= 0).all(axis=1)]
    else:
        graph = np.asarray(mesh.edges)
    vec = _comb(vec, normals, n, graph)
    if not per_face and n > 1:
        # An n-field has no consistent sign along the combing cut, and interpolating opposite
        # vectors inside a face would draw the cut. Each face gets its own copy of its corners,
        # with the directions of corners 1 and 2 chosen next to that of corner 0.
        vec, normals = _align_corners(vec, normals, F, n)
        surf = pv.PolyData(V[F].reshape(-1, 3), _faces_pv(np.arange(3 * nF).reshape(-1, 3)))
        if kind == "point":
            surf.point_data["scalar"] = np.asarray(scalars, dtype=float)[F].reshape(-1)
        elif kind == "cell":
            surf.cell_data["scalar"] = np.asarray(scalars, dtype=float)
    perp = np.cross(normals, vec)
    n_lines = 1 if n <= 2 else (n // 2 if n % 2 == 0 else n)
    imgs = []
    for j in range(n_lines):
        a = np.pi * j / n_lines
        w = np.cos(a) * vec + np.sin(a) * perp
        if per_face:
            w = np.repeat(w, 3, axis=0)      # constant on each face's own three corners
        surf.point_data["v"] = w
        imgs.append(_lic_image(surf, "v", camera, size, matplotlib.colors.to_rgb(color),
                               scalars=kind, cmap=cm, clim=clim, extras=extras))
    return np.exp(np.mean([np.log(np.clip(i, 1e-3, 1)) for i in imgs], axis=0))


def _legend(fig, indices, has_strokes, has_faces):
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    handles = [Line2D([], [], marker="o", linestyle="", markersize=9, markerfacecolor=index_color(q),
                      markeredgecolor="0.3", label=f"index {index_label(q)}") for q in sorted(set(indices))]
    if has_strokes:
        handles.append(Line2D([], [], color=STROKE_COLOR, linewidth=3, label="stroke (direction constraint)"))
    if has_faces:
        handles.append(Patch(facecolor=CONSTRAINT_COLOR, edgecolor="0.5", label="constraint faces"))
    if handles:
        fig.legend(handles=handles, loc="lower center", ncol=min(len(handles), 6), frameon=False, fontsize=9)
    return bool(handles)


def _per_panel(value, k):
    if isinstance(value, list):
        if len(value) != k:
            raise ValueError(f"draw_fields: a per-panel list has {len(value)} entries for {k} panels")
        return value
    return [value] * k


def _per_panel_strokes(strokes, k):
    """A list of polylines for every panel, or a list (one entry per panel) of such lists."""
    if strokes is None or len(strokes) == 0:
        return [()] * k
    if all(s is None or isinstance(s, (list, tuple)) for s in strokes):
        if len(strokes) != k:
            raise ValueError(f"draw_fields: strokes per panel has {len(strokes)} entries for {k} panels")
        return [s or () for s in strokes]
    return [strokes] * k


def draw_fields(mesh, fields, titles, name: str, *, n=1, singularities=None, strokes=(), faces=None,
                scalars=None, scalar_label="", cmap="viridis", clim=None, camera=None, panel_px=(400, 360),
                suptitle=None, meshes=None) -> Path:
    """Write ``name`` (a PNG in :func:`figures_dir`): a row of LIC panels with one legend.

    ``fields``: list of fields (see :func:`render_field`; ``None`` = bare surface). ``n``,
    ``singularities``, ``strokes``, ``faces``, ``scalars`` are one value for all panels or a
    list with one entry per panel; ``meshes`` likewise (default: ``mesh`` for every panel).
    The legend lists the singularity indices that occur, the strokes and constraint faces; a
    colour bar labelled ``scalar_label`` is added when scalars are shown. Returns the path
    relative to the figures folder's parent so that printing it shows no build path.
    """
    import matplotlib

    matplotlib.use("Agg", force=False) if matplotlib.get_backend() == "" else None
    import matplotlib.pyplot as plt

    k = len(fields)
    ns, sings, fcs, scs = (_per_panel(x, k) for x in (n, singularities, faces, scalars))
    strks = _per_panel_strokes(strokes, k)
    ms = meshes or [mesh] * k
    cam = camera or upright_view(np.asarray(mesh.V))
    shared_clim = clim
    if any(s is not None for s in scs) and clim is None:
        vals = np.concatenate([np.asarray(s, float).ravel() for s in scs if s is not None])
        shared_clim = (float(np.nanmin(vals)), float(np.nanmax(vals)))
    imgs = [render_field(m_, f_, n=n_, singularities=s_, strokes=st_, faces=fc_, scalars=sc_, cmap=cmap,
                         clim=shared_clim, camera=cam if m_ is mesh else None, size=panel_px)
            for m_, f_, n_, s_, st_, fc_, sc_ in zip(ms, fields, ns, sings, strks, fcs, scs)]
    w_in = panel_px[0] / 100 * k
    h_in = panel_px[1] / 100 + 0.9
    fig, axes = plt.subplots(1, k, figsize=(w_in, h_in), dpi=100, squeeze=False)
    for ax, img, t in zip(axes[0], imgs, titles):
        ax.imshow(_crop_white(img))
        ax.set_title(t, fontsize=11)
        ax.axis("off")
    idx = [float(q) for s in sings if s is not None for q in np.asarray(s[1]).ravel()]
    has_legend = _legend(fig, idx, any(len(s) for s in strks if s is not None), any(f is not None for f in fcs))
    bar = any(s is not None for s in scs) and all(f is None for f in fcs)
    if suptitle:
        fig.suptitle(suptitle, fontsize=12)
    fig.subplots_adjust(left=0.01, right=0.9 if bar else 0.99, top=0.9,
                        bottom=0.14 if has_legend else 0.02, wspace=0.02)
    if bar:
        sm = plt.cm.ScalarMappable(norm=matplotlib.colors.Normalize(*shared_clim),
                                   cmap=matplotlib.colormaps[cmap] if isinstance(cmap, str) else cmap)
        cax = fig.add_axes([0.92, 0.22 if has_legend else 0.1, 0.014, 0.6])
        cb = fig.colorbar(sm, cax=cax)
        cb.set_label(scalar_label)
    path = figures_dir() / name
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return Path(path.name)


def _crop_white(img: np.ndarray, pad: int = 6) -> np.ndarray:
    mask = (img < 0.985).any(axis=2)
    if not mask.any():
        return img
    rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
    r0, r1 = max(rows[0] - pad, 0), min(rows[-1] + pad + 1, img.shape[0])
    c0, c1 = max(cols[0] - pad, 0), min(cols[-1] + pad + 1, img.shape[1])
    return img[r0:r1, c0:c1]


def draw_arrows(mesh, points, vectors, name: str, *, title="", color="crimson", scale=None,
                camera=None, size=(520, 420), show_edges=True, extra=None) -> Path:
    """Write ``name``: the surface with a few arrows (``points`` (k, 3), ``vectors`` (k, 3)).

    For figures where individual vectors are the point (a basis function, a transport step).
    ``extra(plotter)`` may add more actors. Returns the file name (no build path).
    """
    import pyvista as pv

    V = np.asarray(mesh.V, dtype=float)
    diag = float(np.linalg.norm(V.max(axis=0) - V.min(axis=0)))
    P = np.asarray(points, float).reshape(-1, 3)
    W = np.asarray(vectors, float).reshape(-1, 3)
    mags = np.linalg.norm(W, axis=1)
    s = scale or 0.08 * diag / max(mags.max(), 1e-300)
    p = pv.Plotter(off_screen=True, window_size=size)
    p.set_background("white")
    p.add_mesh(pv.PolyData(V, _faces_pv(np.asarray(mesh.F))), color=SURFACE_COLOR, show_edges=show_edges,
               edge_color="0.6")
    pts = pv.PolyData(P)
    pts["v"] = W * s
    pts["m"] = mags * s
    p.add_mesh(pts.glyph(orient="v", scale="m", factor=1.0), color=color)
    if extra is not None:
        extra(p)
    if title:
        p.add_text(title, font_size=11, color="black")
    p.camera_position = camera or upright_view(V)
    path = figures_dir() / name
    p.screenshot(str(path))
    p.close()
    return Path(path.name)


# ----------------------------------------------------------------------------------------------
# Convergence plots
# ----------------------------------------------------------------------------------------------

def fitted_rate(h, err) -> float:
    """Least-squares slope of log(err) against log(h) (the observed order of convergence)."""
    h, err = np.asarray(h, float), np.asarray(err, float)
    if len(h) < 2 or (err <= 0).any() or not np.isfinite(err).all():
        raise ValueError(f"fitted_rate: needs >= 2 positive finite errors, got {err.tolist()}")
    return float(np.polyfit(np.log(h), np.log(err), 1)[0])


def convergence_plot(h, series: dict, name: str, *, title="", xlabel="mean edge length $h$",
                     ylabel="relative error", decreasing=True) -> dict:
    """Write ``name``: a log-log convergence plot; return ``{label: fitted rate}``.

    ``h`` is the mesh size of each level (or a dict label -> sizes when the series were
    measured on different meshes); ``series`` maps a label to ``(errors, theoretical rate)``.
    Each series is drawn as markers with its least-squares fit (dashed, slope in the legend);
    each distinct theoretical rate as a reference triangle under the data.
    """
    import matplotlib.pyplot as plt
    from matplotlib.ticker import FixedLocator, NullFormatter, NullLocator

    outside = len(series) > 3          # many series: the legend goes beside the axes, not over the data
    fig, ax = plt.subplots(figsize=(9.6 if outside else 6.4, 4.2), dpi=100)
    rates, all_h, all_e = {}, [], []
    theories = {}
    for label, (err, theory) in series.items():
        hh = np.asarray(h[label] if isinstance(h, dict) else h, float)
        e = np.asarray(err, float)
        r = fitted_rate(hh, e)
        rates[label] = r
        c = np.polyfit(np.log(hh), np.log(e), 1)
        (line,) = ax.loglog(hh, e, "o", markersize=6)
        hx = np.array([hh.min(), hh.max()])
        ax.loglog(hx, np.exp(c[1]) * hx ** c[0], "--", color=line.get_color(),
                  label=f"{label}: slope {r:.2f} (theory {theory:g})")
        theories.setdefault(float(theory), []).append((hh, e))
        all_h += list(hh)
        all_e += list(e)
    hmin, hmax = min(all_h), max(all_h)
    emin = min(all_e)
    lo, span = np.log(hmin), np.log(hmax) - np.log(hmin)
    n_tri = len(theories)
    for k, rate in enumerate(sorted(theories)):
        # reference triangles side by side in a band under all the data
        a0 = 0.08 + k * 0.9 / n_tri
        x0, x1 = np.exp(lo + a0 * span), np.exp(lo + (a0 + 0.75 * 0.9 / n_tri) * span)
        y0 = emin * 0.35
        y1 = y0 * (x1 / x0) ** rate
        ax.plot([x0, x1, x1, x0], [y0, y0, y1, y0], "-", color="0.35", linewidth=1)
        ax.text(x1 * 1.03, np.sqrt(y0 * y1), f"{rate:g}", va="center", fontsize=9, color="0.25")
        ax.text(np.sqrt(x0 * x1), y0 * 0.8, "reference slope", ha="center", va="top", fontsize=8, color="0.35")
    ax.set_ylim(emin * 0.35 * 0.55, None)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    hs = np.unique(np.round(all_h, 12))
    if len(hs) <= 8:
        ax.xaxis.set_major_locator(FixedLocator(hs))
        ax.xaxis.set_minor_locator(NullLocator())
        ax.set_xticklabels([f"{x:.3g}" for x in hs], fontsize=9)
    else:
        ax.xaxis.set_minor_formatter(NullFormatter())
    ax.grid(True, which="major", alpha=0.3)
    ax.set_xlim(hmin / 1.15, hmax * 1.3)
    if title:
        ax.set_title(title, fontsize=11)
    if outside:
        ax.legend(fontsize=9, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0)
    else:
        ax.legend(fontsize=9, loc="upper left")
    fig.tight_layout()
    path = figures_dir() / name
    fig.savefig(path)
    plt.close(fig)
    return rates
