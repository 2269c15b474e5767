"""The visuals of any URDF, meshes included: Pinocchio's geometry model and the mesh data.

:func:`load_robot_visuals` builds the kinematic model (with an optional floating root
joint) and Pinocchio's VISUAL geometry model, resolves every ``<mesh filename=…>``
(``package://``, ``file://``, absolute or relative to the URDF) and reads the mesh files
with trimesh (STL, Collada DAE, OBJ), so that a replay can embed them in one HTML file.

Each visual (one Pinocchio geometry object) becomes :class:`VisualParts`: one or more
:class:`MeshPart` s in the geometry frame (the URDF ``scale`` applied, vertices welded),
coloured by the URDF material when the URDF gives one, otherwise by the mesh file's own
materials (a Collada file's colours), otherwise light grey. Boxes, cylinders, spheres
and capsules are kept as primitives (:class:`ShapePart`).
"""

from __future__ import annotations

import importlib.metadata
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from pa_osc.errors import ConfigError

__all__ = [
    "ROOT_JOINTS",
    "MeshPart",
    "RobotVisuals",
    "ShapePart",
    "VisualParts",
    "default_package_dirs",
    "load_robot_visuals",
    "read_mesh",
    "resolve_mesh",
]

ROOT_JOINTS = ("planar", "free", "fixed")
"""Root joints a model replay knows: Pinocchio's planar joint (q: x, y, cos θ, sin θ),
its free flyer (q: x, y, z, qx, qy, qz, qw) or none (``"fixed"`` or None)."""
MESH_INSTALL_HINT = (
    "reading mesh files needs trimesh (and pycollada for .dae): pip install 'pa_osc[viz]'"
)
_GREY = (0.8, 0.8, 0.8, 1.0)


@dataclass(frozen=True)
class MeshPart:
    """A triangle mesh of one colour, in its visual's geometry frame.

    Attributes:
        vertices: (V, 3) positions in [m], the URDF mesh scale applied.
        faces: (F, 3) vertex indices.
        rgba: colour, components in [0, 1].
    """

    vertices: np.ndarray
    faces: np.ndarray
    rgba: tuple[float, float, float, float]


@dataclass(frozen=True)
class ShapePart:
    """A primitive shape centred in its visual's geometry frame.

    Attributes:
        kind: ``"box"``, ``"cylinder"``, ``"sphere"`` or ``"capsule"`` (axes along z).
        size: box (x, y, z) lengths, cylinder / capsule (radius, length) or sphere
            (radius,), in [m].
        rgba: colour, components in [0, 1].
    """

    kind: str
    size: tuple[float, ...]
    rgba: tuple[float, float, float, float]


@dataclass(frozen=True)
class VisualParts:
    """One URDF ``<visual>`` (one Pinocchio geometry object) and what draws it.

    Attributes:
        name: the geometry object's name (``<link>_<k>``).
        index: its index in the geometry model (``data.oMg[index]`` is its world pose).
        link: the URDF link it is fixed to.
        parts: the meshes or the primitive that draw it.
        source: the mesh file read ('' for a primitive).
    """

    name: str
    index: int
    link: str
    parts: tuple[MeshPart | ShapePart, ...]
    source: str


@dataclass(frozen=True)
class RobotVisuals:
    """A URDF's kinematic model, visual geometry model and drawable visuals.

    Attributes:
        model: the Pinocchio model (with the root joint asked for).
        geometry: Pinocchio's VISUAL geometry model.
        visuals: every visual, in the geometry model's order.
        root_joint: ``"planar"``, ``"free"`` or None.
    """

    model: Any
    geometry: Any
    visuals: tuple[VisualParts, ...]
    root_joint: str | None

    def mesh_bytes(self) -> int:
        """Bytes of vertex and index data of all meshes (as float32 / uint32)."""
        return sum(
            part.vertices.size * 4 + part.faces.size * 4
            for visual in self.visuals
            for part in visual.parts
            if isinstance(part, MeshPart)
        )


def default_package_dirs() -> list[Path]:
    """Folders that hold installed ROS-style packages: example-robot-data's ``share``.

    ``package://example-robot-data/robots/…`` resolves under them. Empty when the
    example-robot-data wheel is not installed.
    """
    try:
        files = importlib.metadata.files("example-robot-data") or []
    except importlib.metadata.PackageNotFoundError:
        return []
    for file in files:
        if str(file).endswith("share/example-robot-data/package.xml"):
            return [Path(str(file.locate())).parent.parent]
    return []


def _urdf_text(urdf: str | Path) -> tuple[str, Path | None]:
    """The URDF text and its file (None when given as text)."""
    if isinstance(urdf, str) and urdf.lstrip().startswith("<"):
        return urdf, None
    path = Path(urdf)
    try:
        return path.read_text(encoding="utf-8"), path
    except OSError as exc:
        raise ConfigError(
            f"{path}: cannot read the URDF ({exc.strerror or exc}); give the URDF text or "
            "an existing .urdf file"
        ) from exc


def resolve_mesh(
    filename: str, package_dirs: Sequence[str | Path], urdf_dir: Path | None = None
) -> Path:
    """The file a URDF ``<mesh filename=…>`` names, as Pinocchio resolves it.

    ``package://pkg/rest`` is looked up as ``<dir>/pkg/rest`` in each package dir,
    ``file://`` and absolute paths are taken as they are, other paths relative to the
    URDF's folder (and the package dirs).

    Raises:
        ConfigError: no such file; the message names it and every folder searched.
    """
    searched: list[Path] = []
    if filename.startswith("package://"):
        relative = filename.removeprefix("package://")
        candidates = [Path(d) / relative for d in package_dirs]
    elif filename.startswith("file://"):
        candidates = [Path(filename.removeprefix("file://"))]
    elif Path(filename).is_absolute():
        candidates = [Path(filename)]
    else:
        bases = ([urdf_dir] if urdf_dir is not None else []) + [Path(d) for d in package_dirs]
        candidates = [base / filename for base in bases]
    for candidate in candidates:
        searched.append(candidate.parent)
        if candidate.is_file():
            return candidate
    where = ", ".join(str(d) for d in package_dirs) or "none given"
    raise ConfigError(
        f"mesh file {filename!r} not found (looked in {', '.join(map(str, searched)) or '-'}; "
        f"package dirs: {where}); give the folder that holds the package as package_dirs= "
        "(a rollout: meta 'package_dirs'); example-robot-data's is found when installed"
    )


def _mesh_filenames(text: str) -> list[str]:
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise ConfigError(f"URDF: not well-formed XML ({exc})") from exc
    return [
        mesh.get("filename", "")
        for link in root.findall("link")
        for visual in link.findall("visual")
        for mesh in visual.iter("mesh")
    ]


def _weld(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Merge duplicate vertices (exactly equal after float32 rounding) and drop unused ones."""
    rounded = np.ascontiguousarray(vertices, dtype=np.float32)
    unique, inverse = np.unique(rounded, axis=0, return_inverse=True)
    return unique, inverse.reshape(-1)[faces].astype(np.uint32)


def read_mesh(path: Path, scale: Sequence[float] = (1.0, 1.0, 1.0)) -> list[MeshPart]:
    """The triangle meshes of one mesh file, one per colour, scaled by ``scale``.

    Colours come from the file (Collada materials, OBJ ``.mtl``, per-face colours); a
    file without any is light grey.

    Raises:
        ConfigError: trimesh cannot read the file (naming it).
        ImportError: trimesh is not installed (with the install hint).
    """
    try:
        import trimesh
    except ImportError as exc:  # pragma: no cover - exercised only without the extra
        raise ImportError(MESH_INSTALL_HINT) from exc
    try:
        scene: Any = trimesh.load(str(path), force="scene")
        meshes = [m for m in scene.dump() if isinstance(m, trimesh.Trimesh) and len(m.faces)]
    except ImportError as exc:  # pragma: no cover - pycollada missing
        raise ImportError(MESH_INSTALL_HINT) from exc
    except Exception as exc:
        raise ConfigError(
            f"{path}: cannot read the mesh ({type(exc).__name__}: {exc}); give an STL, "
            "Collada (.dae) or OBJ file"
        ) from exc
    if not meshes:
        raise ConfigError(f"{path}: the mesh file holds no triangles")
    by_colour: dict[tuple[float, ...], list[tuple[np.ndarray, np.ndarray]]] = {}
    for mesh in meshes:
        vertices = np.asarray(mesh.vertices, dtype=float) * np.asarray(scale, dtype=float)
        faces = np.asarray(mesh.faces, dtype=np.int64)
        for rgba, selected in _face_colours(mesh):
            by_colour.setdefault(rgba, []).append((vertices, faces[selected]))
    parts = []
    for rgba, pieces in by_colour.items():
        offsets = np.cumsum([0] + [v.shape[0] for v, _ in pieces[:-1]])
        vertices = np.vstack([v for v, _ in pieces])
        faces = np.vstack([f + o for (_, f), o in zip(pieces, offsets, strict=True)])
        welded, indices = _weld(vertices, faces)
        parts.append(MeshPart(welded, indices, (rgba[0], rgba[1], rgba[2], rgba[3])))
    return parts


def _face_colours(mesh: Any) -> list[tuple[tuple[float, ...], np.ndarray]]:
    """(rgba, face mask) groups of a trimesh mesh by its visual's colour."""
    everything = np.ones(len(mesh.faces), dtype=bool)
    visual = getattr(mesh, "visual", None)
    kind = getattr(visual, "kind", None)
    if kind == "face" or kind == "vertex":
        face_colors: Any = visual.face_colors  # type: ignore[union-attr]
        colours = np.asarray(face_colors, dtype=np.float64)[:, :4] / 255.0
        keys, inverse = np.unique(np.round(colours, 3), axis=0, return_inverse=True)
        return [(tuple(map(float, k)), inverse.reshape(-1) == i) for i, k in enumerate(keys)]
    material = getattr(visual, "material", None)
    main = getattr(material, "main_color", None)
    if main is not None:
        rgba = tuple(float(c) / 255.0 for c in np.asarray(main)[:4])
        return [(rgba, everything)]
    return [(_GREY, everything)]


def _shape(geometry: Any, rgba: tuple[float, float, float, float]) -> ShapePart | None:
    kind = type(geometry).__name__
    if kind == "Box":
        return ShapePart("box", tuple(float(2 * h) for h in geometry.halfSide), rgba)
    if kind == "Cylinder":
        return ShapePart("cylinder", (float(geometry.radius), 2 * float(geometry.halfLength)), rgba)
    if kind == "Capsule":
        return ShapePart("capsule", (float(geometry.radius), 2 * float(geometry.halfLength)), rgba)
    if kind == "Sphere":
        return ShapePart("sphere", (float(geometry.radius),), rgba)
    return None


def _root(root_joint: str | None) -> Any:
    import pinocchio as pin

    if root_joint in (None, "fixed"):
        return None
    if root_joint == "planar":
        return pin.JointModelPlanar()
    if root_joint == "free":
        return pin.JointModelFreeFlyer()
    raise ConfigError(
        f"root_joint {root_joint!r} is not one of 'planar', 'free', 'fixed' (or None)"
    )


def load_robot_visuals(
    urdf: str | Path,
    package_dirs: Sequence[str | Path] | None = None,
    root_joint: str | None = None,
) -> RobotVisuals:
    """Build the model and read every visual of ``urdf``, meshes included.

    Args:
        urdf: the URDF text, or the path of a ``.urdf`` file.
        package_dirs: folders that hold the packages ``package://`` names (None:
            :func:`default_package_dirs`, where example-robot-data is installed).
        root_joint: ``"planar"`` or ``"free"`` for a floating base, ``"fixed"`` / None
            for a base fixed to the world.

    Raises:
        ConfigError: the URDF cannot be read, a mesh file is missing (naming it and the
            folders searched) or unreadable, or ``root_joint`` is unknown.
    """
    import pinocchio as pin

    text, path = _urdf_text(urdf)
    dirs = [Path(d) for d in (default_package_dirs() if package_dirs is None else package_dirs)]
    urdf_dir = path.parent if path is not None else None
    files = {name: resolve_mesh(name, dirs, urdf_dir) for name in _mesh_filenames(text) if name}
    root = _root(root_joint)
    try:
        model = pin.buildModelFromXML(text) if root is None else pin.buildModelFromXML(text, root)
        geometry = pin.buildGeomFromUrdfString(
            model, text, pin.GeometryType.VISUAL, package_dirs=[str(d) for d in dirs]
        )
    except (ValueError, RuntimeError) as exc:
        raise ConfigError(f"URDF: Pinocchio cannot read it ({exc})") from exc
    by_path = {str(p.resolve()): p for p in files.values()}
    visuals = []
    for index, obj in enumerate(geometry.geometryObjects):
        rgba = (*map(float, obj.meshColor),) if obj.overrideMaterial else None
        colour = rgba if rgba is not None else _GREY
        link = str(model.frames[obj.parentFrame].name)
        shape = _shape(obj.geometry, (colour[0], colour[1], colour[2], colour[3]))
        if shape is not None:
            visuals.append(VisualParts(str(obj.name), index, link, (shape,), ""))
            continue
        mesh_path = Path(obj.meshPath)
        mesh_path = by_path.get(str(mesh_path.resolve()), mesh_path)
        parts = read_mesh(mesh_path, [float(s) for s in obj.meshScale])
        if rgba is not None:  # the URDF's material wins over the file's colours
            parts = [
                MeshPart(p.vertices, p.faces, (rgba[0], rgba[1], rgba[2], rgba[3])) for p in parts
            ]
            parts = [_merge(parts)]
        visuals.append(VisualParts(str(obj.name), index, link, tuple(parts), str(mesh_path)))
    name = None if root is None else root_joint
    return RobotVisuals(model=model, geometry=geometry, visuals=tuple(visuals), root_joint=name)


def _merge(parts: list[MeshPart]) -> MeshPart:
    offsets = np.cumsum([0] + [p.vertices.shape[0] for p in parts[:-1]])
    vertices = np.vstack([p.vertices for p in parts])
    faces = np.vstack([p.faces + o for p, o in zip(parts, offsets, strict=True)]).astype(np.uint32)
    return MeshPart(vertices, faces, parts[0].rgba)
