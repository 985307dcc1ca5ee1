#pragma once
/// chimera::bridge: exact conversions between rigid bodies and particle clusters.
///
/// Everything is a pure function on neutral values (RigidState, ShapeDesc, ClusterTemplate);
/// only bullet_translation.h/.cpp and bullet_math.h know Bullet. Mass, centre of mass, inertia,
/// pose, momenta and (where physics allows) kinetic energy survive every conversion. The design
/// (sampling, rigid <-> cluster, fracture, per-frame fit and skinning) is in bridge/README.md,
/// "Design". Units SI; invalid input throws chimera::Error naming the field and value.

#include <chimera/bridge/bullet_translation.h>
#include <chimera/bridge/cluster_template.h>
#include <chimera/bridge/conversion.h>
#include <chimera/bridge/fragments.h>
#include <chimera/bridge/rigid_state.h>
#include <chimera/bridge/shape_desc.h>
#include <chimera/bridge/skinning.h>
