"""The MuJoCo scene as triangle meshes: every visible primitive geom (plane, sphere, capsule,
ellipsoid, cylinder, box, mesh) becomes a trimesh in its body's frame, with the colour MuJoCo
renders it in (the geom's rgba, or its material's, or the mean colour of the material's
texture). The viewer and the clip renderer thus show the same geometry and colours."""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np
import trimesh

# MuJoCo shows geom groups 0-2 by default; 3+ hold helpers (sites are separate anyway).
VISIBLE_GROUPS = (0, 1, 2)
# A plane of size 0 is infinite in MuJoCo; the viewer draws this much of it (half-extent, m).
INFINITE_PLANE_HALF_EXTENT = 3.0
MESH_SECTIONS = 32  # segments around cylinders and capsules
SPHERE_SUBDIVISIONS = 3


@dataclass
class GeomMesh:
    name: str
    mesh: trimesh.Trimesh  # vertices in the body frame
    rgba: tuple[float, float, float, float]
    flat: bool = False  # flat shading (boxes and planes have few vertices)


@dataclass
class BodyGeometry:
    body_id: int
    name: str
    geoms: list[GeomMesh] = field(default_factory=list)


def _quat_to_matrix(quat: np.ndarray) -> np.ndarray:
    mat = np.empty(9)
    mujoco.mju_quat2Mat(mat, np.asarray(quat, dtype=float))
    return mat.reshape(3, 3)


def primitive_mesh(geom_type: int, size: np.ndarray) -> trimesh.Trimesh:
    """A mesh of one MuJoCo primitive in the geom's own frame (MuJoCo's size conventions:
    half-extents, radius and half-length along z)."""
    t = mujoco.mjtGeom
    if geom_type == t.mjGEOM_BOX:
        return trimesh.creation.box(extents=2.0 * np.asarray(size[:3]))
    if geom_type == t.mjGEOM_SPHERE:
        return trimesh.creation.icosphere(subdivisions=SPHERE_SUBDIVISIONS, radius=float(size[0]))
    if geom_type == t.mjGEOM_ELLIPSOID:
        sphere = trimesh.creation.icosphere(subdivisions=SPHERE_SUBDIVISIONS, radius=1.0)
        sphere.apply_scale(np.asarray(size[:3]))
        return sphere
    if geom_type == t.mjGEOM_CAPSULE:
        return trimesh.creation.capsule(height=2.0 * float(size[1]), radius=float(size[0]),
                                        count=[MESH_SECTIONS, MESH_SECTIONS // 2])
    if geom_type == t.mjGEOM_CYLINDER:
        return trimesh.creation.cylinder(radius=float(size[0]), height=2.0 * float(size[1]), sections=MESH_SECTIONS)
    if geom_type == t.mjGEOM_PLANE:
        hx = float(size[0]) or INFINITE_PLANE_HALF_EXTENT
        hy = float(size[1]) or INFINITE_PLANE_HALF_EXTENT
        vertices = np.array([[-hx, -hy, 0.0], [hx, -hy, 0.0], [hx, hy, 0.0], [-hx, hy, 0.0]])
        return trimesh.Trimesh(vertices, np.array([[0, 1, 2], [0, 2, 3]]), process=False)
    raise ValueError(f"geom type {geom_type} has no primitive mesh (supported: plane, sphere, capsule, "
                     "ellipsoid, cylinder, box, mesh)")


def _model_mesh(model: mujoco.MjModel, mesh_id: int) -> trimesh.Trimesh:
    v0, nv = model.mesh_vertadr[mesh_id], model.mesh_vertnum[mesh_id]
    f0, nf = model.mesh_faceadr[mesh_id], model.mesh_facenum[mesh_id]
    return trimesh.Trimesh(model.mesh_vert[v0:v0 + nv].copy(), model.mesh_face[f0:f0 + nf].copy(), process=False)


def _texture_mean_rgb(model: mujoco.MjModel, tex_id: int) -> np.ndarray | None:
    try:
        adr, h, w, c = (int(model.tex_adr[tex_id]), int(model.tex_height[tex_id]),
                        int(model.tex_width[tex_id]), int(model.tex_nchannel[tex_id]))
        pixels = model.tex_data[adr:adr + h * w * c].reshape(-1, c)[:, :3]
        return pixels.mean(axis=0) / 255.0
    except (AttributeError, IndexError, ValueError):
        return None


def geom_rgba(model: mujoco.MjModel, geom_id: int) -> tuple[float, float, float, float]:
    """The colour MuJoCo draws a geom in: its material's (tinted by a texture's mean colour)
    when it has one, else the geom's own rgba."""
    mat_id = int(model.geom_matid[geom_id])
    if mat_id < 0:
        r, g, b, a = (float(v) for v in model.geom_rgba[geom_id])
        return r, g, b, a
    rgba = np.array(model.mat_rgba[mat_id], dtype=float)
    tex_ids = np.atleast_1d(model.mat_texid[mat_id])
    tex_ids = tex_ids[tex_ids >= 0]
    if len(tex_ids):
        mean = _texture_mean_rgb(model, int(tex_ids[0]))
        if mean is not None:
            rgba[:3] *= mean
    r, g, b, a = (float(v) for v in rgba)
    return r, g, b, a


def geom_mesh(model: mujoco.MjModel, geom_id: int) -> trimesh.Trimesh:
    """The geom's mesh with its pose in the body frame applied."""
    geom_type = int(model.geom_type[geom_id])
    if geom_type == mujoco.mjtGeom.mjGEOM_MESH:
        mesh = _model_mesh(model, int(model.geom_dataid[geom_id]))
    else:
        mesh = primitive_mesh(geom_type, model.geom_size[geom_id])
    transform = np.eye(4)
    transform[:3, :3] = _quat_to_matrix(model.geom_quat[geom_id])
    transform[:3, 3] = model.geom_pos[geom_id]
    mesh.apply_transform(transform)
    return mesh


def body_geometries(model: mujoco.MjModel, groups: tuple[int, ...] = VISIBLE_GROUPS) -> list[BodyGeometry]:
    """Every body with at least one visible geom, in body-id order (0 = the world)."""
    bodies: dict[int, BodyGeometry] = {}
    for geom_id in range(model.ngeom):
        if int(model.geom_group[geom_id]) not in groups:
            continue
        rgba = geom_rgba(model, geom_id)
        if rgba[3] <= 0.0:
            continue
        if int(model.geom_type[geom_id]) == mujoco.mjtGeom.mjGEOM_HFIELD:
            continue  # no height fields in this project's scene
        body_id = int(model.geom_bodyid[geom_id])
        body = bodies.setdefault(body_id, BodyGeometry(body_id, model.body(body_id).name or "world"))
        name = model.geom(geom_id).name or f"geom{geom_id}"
        flat = int(model.geom_type[geom_id]) in (mujoco.mjtGeom.mjGEOM_BOX, mujoco.mjtGeom.mjGEOM_PLANE)
        body.geoms.append(GeomMesh(name, geom_mesh(model, geom_id), rgba, flat))
    return [bodies[k] for k in sorted(bodies)]


def descendants(model: mujoco.MjModel, root: str) -> set[int]:
    """Ids of ``root`` and every body below it in the kinematic tree."""
    root_id = model.body(root).id
    out = {root_id}
    for body_id in range(model.nbody):
        parent = body_id
        while parent > 0:
            if parent == root_id:
                out.add(body_id)
                break
            parent = int(model.body_parentid[parent])
    return out
