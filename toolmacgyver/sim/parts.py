"""Scenario parts as robosuite objects: a free body with collision and visual geoms and one site per magnet."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from robosuite.models.objects import MujocoGeneratedObject
from robosuite.utils.mjcf_utils import add_prefix, array_to_string, new_body, new_element, new_geom, new_site

from .. import rotations
from .geometry import Geom, mass_properties, part_geoms, part_mesh

#: Magnet sites are drawn in site group 3, which offscreen perception renders hide (MuJoCo's default sitegroup
#: shows 0-2), so the camera sees the parts as a depth sensor would.
MAGNET_SITE_GROUP = 3
MAGNET_RGBA = {"N": (0.85, 0.1, 0.1, 1.0), "S": (0.1, 0.2, 0.85, 1.0)}


class PartObject(MujocoGeneratedObject):
    """A candidate part of a scenario (a :class:`toolmacgyver.scenario.PartSpec`) as a robosuite object.

    Names: root body ``part_<id>_root``, free joint ``part_<id>_joint0``, magnet sites ``part_<id>_magnet<k>``
    (site z axis = the magnet's outward axis). The body carries explicit mass properties computed from the part's
    surface, so the convex collision pieces of a concave part do not inflate its mass.
    """

    def __init__(self, spec, *, source_dir: Path | None = None, cache_dir: Path | None = None):
        super().__init__(obj_type="all", duplicate_collision_geoms=False)
        self.spec = spec
        self._name = f"part_{spec.id}"
        self.geoms: list[Geom] = part_geoms(spec, source_dir=source_dir, cache_dir=cache_dir)
        self.mass_properties = mass_properties(spec, source_dir=source_dir)
        self.mesh = part_mesh(spec, source_dir=source_dir)
        self._bounds = np.asarray(self.mesh.bounds)
        self._obj = self._get_object_subtree()
        self._get_object_properties()
        add_prefix(root=self.asset, prefix=self.naming_prefix, exclude=self.exclude_from_prefixing)

    @property
    def magnet_sites(self) -> list[str]:
        return [f"{self.naming_prefix}magnet{k}" for k in range(len(self.spec.magnets))]

    def _get_object_subtree(self):
        spec = self.spec
        body = new_body(name="root")
        body.append(new_element("joint", name="joint0", type="free", damping="0.0005"))
        props = self.mass_properties
        inertia = props.inertia
        body.append(
            new_element(
                "inertial",
                name=None,
                pos=array_to_string(props.center_of_mass),
                mass=f"{props.mass:.6g}",
                fullinertia=array_to_string(
                    [inertia[0, 0], inertia[1, 1], inertia[2, 2], inertia[0, 1], inertia[0, 2], inertia[1, 2]]
                ),
            )
        )
        friction = array_to_string(spec.friction)
        rgba = array_to_string(spec.color)
        n_collision = 0
        has_visual_mesh = any(g.kind == "mesh" and not g.collision for g in self.geoms)
        for k, geom in enumerate(self.geoms):
            attributes = {"pos": array_to_string(geom.position), "quat": array_to_string(geom.quat_wxyz)}
            if geom.kind == "mesh":
                mesh_name = f"mesh{k}"
                self.asset.append(
                    new_element(
                        "mesh",
                        name=mesh_name,
                        vertex=" ".join(f"{v:.6g}" for v in geom.vertices.ravel()),
                        face=" ".join(str(int(f)) for f in geom.faces.ravel()),
                    )
                )
                attributes["mesh"] = mesh_name
                size = (0.01,)
            else:
                size = geom.size
            if geom.collision:
                body.append(
                    new_geom(
                        name=f"g{n_collision}",
                        type=geom.kind,
                        size=size,
                        group=0,
                        friction=friction,
                        condim="4",
                        rgba=rgba,
                        solref="0.01 1",
                        **attributes,
                    )
                )
                n_collision += 1
            if not geom.collision or not has_visual_mesh:
                body.append(
                    new_geom(
                        name=f"v{k}",
                        type=geom.kind,
                        size=size,
                        group=1,
                        contype="0",
                        conaffinity="0",
                        mass="0",
                        rgba=rgba,
                        **attributes,
                    )
                )
        for k, magnet in enumerate(spec.magnets):
            body.append(
                new_site(
                    name=f"magnet{k}",
                    pos=magnet.position,
                    quat=array_to_string(rotations.quat_from_z_axis(magnet.axis)),
                    size=(0.006, 0.002),
                    type="cylinder",
                    rgba=MAGNET_RGBA[magnet.polarity],
                    group=str(MAGNET_SITE_GROUP),
                )
            )
        body.append(new_site(name="default_site", pos=(0, 0, 0), size=(0.002,), rgba=(1, 0, 0, 0)))
        return body

    @property
    def bottom_offset(self):
        return np.array([0.0, 0.0, self._bounds[0, 2]])

    @property
    def top_offset(self):
        return np.array([0.0, 0.0, self._bounds[1, 2]])

    @property
    def horizontal_radius(self):
        return float(np.linalg.norm(np.abs(self._bounds[:, :2]).max(axis=0)))

    def get_bounding_box_half_size(self):
        return np.abs(self._bounds).max(axis=0)
