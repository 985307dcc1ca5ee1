#pragma once
/// chimera::bridge: exact conversions between rigid bodies and particle clusters.
///
/// Design
/// ------
/// A body in Chimera is either a Bullet rigid body or a group of XPBD particles, and may switch
/// between the two at any step boundary. A player must not notice the switch: the bridge's job
/// is that mass, centre of mass, inertia, pose, linear and angular momentum and (where physics
/// allows) kinetic energy survive it. Everything here is a pure function on neutral values
/// (RigidState, ShapeDesc, ClusterTemplate); only bullet_translation.h/.cpp know Bullet, so the
/// conversions are unit-tested without a Bullet world or a particle world.
///
/// 1. Sampling (cluster_template.h). A shape is filled with particles on a cell-centred
///    lattice of spacing 2r, never fewer than two layers along any axis (a flat sample has a
///    singular second moment and cannot carry an inertia). The sample is then shifted so its
///    centroid is the body's centre of mass and mapped by T = S*^(1/2) S^(-1/2), which makes its
///    second moment, hence its full inertia tensor, equal the body's (bridge/README.md,
///    "Sampling"). The inertia matched is the one the Bullet body really has, including Bullet's
///    bounding-box approximations for capsules, cones, hulls and compounds (bulletLocalInertia).
///    The result is an immutable ClusterTemplate, built once per shape + mass + settings and shared
///    by std::shared_ptr<const ClusterTemplate> among all bodies and switches that use it.
///
/// 2. Rigid -> cluster (conversion.h). x_i = c + R r_i, v_i = v + omega x R r_i. Because the
///    template's moments are the body's, momentum, angular momentum and kinetic energy are equal
///    up to float rounding. Constraints: one shape-matching cluster, a lattice distance network
///    (faces + diagonals, XPBD compliance, optionally breakable), or both.
///
/// 3. Cluster -> rigid. M, c and v from sums; R by warm-started robust rotation extraction
///    (pbd::extractRotation, Mueller et al. 2016) of A = sum m_i p_i r_i^T; omega = I^-1 L.
///    Momenta are exact by construction. Kinetic energy in vibration is lost, and reported
///    (ConversionReport). With snap-back the body keeps its template; with keepDent the deformed
///    particles become the new rest shape, a convex hull and the particles' exact inertia, so
///    the energy can only drop.
///
/// 4. Fracture (fragments.h): connected components of the unbroken links, each a rigid state
///    from its own particles (momentum exact per fragment), with a hull and, when solid, a
///    template to become particles again.
///
/// 5. Every frame (conversion.h, skinning.h): fitCluster gives the renderer a body transform
///    without converting, and a render mesh bound to nearby particles follows the deformation.
///
/// Units are SI; floats like Debian's Bullet, with sums in double. Invalid input throws
/// chimera::Error naming the field and value; no function returns NaN.

#include <chimera/bridge/bullet_translation.h>
#include <chimera/bridge/cluster_template.h>
#include <chimera/bridge/conversion.h>
#include <chimera/bridge/fragments.h>
#include <chimera/bridge/rigid_state.h>
#include <chimera/bridge/shape_desc.h>
#include <chimera/bridge/skinning.h>
