"""The kinematic copy the IK works on: the chain of bodies and joints from the world to a site, nothing else.

Its kinematics equal the full model's for any values of the chain's joints, so an IK on it is as small as the
arm, whatever the scene holds (every free part and bean of the full model is 6 more degrees of freedom).
"""

from __future__ import annotations

import mujoco

from ..errors import InputError


def kinematic_chain(model: mujoco.MjModel, site: str) -> mujoco.MjModel:
    """A model of only what moves ``site``: the bodies from the world to the site's body, each with its
    pose relative to its parent, its joints (type, anchor, axis, range, reference) and the site; unit
    masses, no geoms. Its kinematics equal the full model's for any values of the chain's joints, and an
    IK on it is as small as the arm."""
    site_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, site)
    if site_id < 0:
        raise InputError(f"no site {site!r} in the model")
    chain, body = [], int(model.site_bodyid[site_id])
    while body != 0:
        chain.append(body)
        body = int(model.body_parentid[body])
    spec = mujoco.MjSpec()
    spec.compiler.degree = False
    parent = spec.worldbody
    kinds = {int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)}
    for body in reversed(chain):
        new = parent.add_body(
            name=model.body(body).name or f"body{body}",
            pos=model.body_pos[body],
            quat=model.body_quat[body],
            mass=1.0,
            inertia=[1e-3, 1e-3, 1e-3],
            explicitinertial=True,
        )
        start, count = int(model.body_jntadr[body]), int(model.body_jntnum[body])
        for joint in range(start, start + count):
            if int(model.jnt_type[joint]) not in kinds:
                raise InputError(
                    f"ArmIK: joint {model.joint(joint).name!r} between the world and site {site!r} is not a "
                    "hinge or slide joint; the IK handles fixed-base chains of hinges and slides"
                )
            new.add_joint(
                name=model.joint(joint).name or f"joint{joint}",
                type=mujoco.mjtJoint(int(model.jnt_type[joint])),
                pos=model.jnt_pos[joint],
                axis=model.jnt_axis[joint],
                range=model.jnt_range[joint],
                limited=mujoco.mjtLimited.mjLIMITED_TRUE
                if model.jnt_limited[joint]
                else mujoco.mjtLimited.mjLIMITED_FALSE,
                ref=float(model.qpos0[model.jnt_qposadr[joint]]),
            )
        parent = new
    parent.add_site(name=site, pos=model.site_pos[site_id], quat=model.site_quat[site_id])
    return spec.compile()
