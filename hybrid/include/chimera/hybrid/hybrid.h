#pragma once
/// chimera::hybrid: HybridWorld, bodies that are Bullet rigid bodies or XPBD particle clusters
/// and switch between the two while the game runs (design notes: hybrid/README.md).

#include <chimera/hybrid/body.h>
#include <chimera/hybrid/debug_draw.h>
#include <chimera/hybrid/events.h>
#include <chimera/hybrid/hybrid_world.h>
#include <chimera/hybrid/joints.h>
#include <chimera/hybrid/spatial_queries.h>
