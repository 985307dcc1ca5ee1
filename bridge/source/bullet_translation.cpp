// The one file of the bridge that includes Bullet: Bullet shapes and bodies <-> neutral types.
#include <chimera/bridge/bullet_math.h>
#include <chimera/bridge/bullet_translation.h>

#include "mass_moments.h"

#include <BulletCollision/Gimpact/btGImpactShape.h>
#include <btBulletDynamicsCommon.h>

#include <cstddef>

namespace chimera::bridge {

using detail::fail;

// Declaration order matters: `shape` is destroyed first, before what it references.
struct BulletShape::Storage {
  std::vector<BulletShape> children;
  std::vector<btScalar> vertices;
  std::vector<int> indices;
  std::unique_ptr<btTriangleIndexVertexArray> mesh;
  std::unique_ptr<btCollisionShape> shape;
};

BulletShape::BulletShape() = default;
BulletShape::~BulletShape() = default;
BulletShape::BulletShape(BulletShape&&) noexcept = default;
BulletShape& BulletShape::operator=(BulletShape&&) noexcept = default;
btCollisionShape* BulletShape::get() const {
  return storage_ ? storage_->shape.get() : nullptr;
}

BulletShape makeBulletShape(const ShapeDesc& s) {
  validate(s);
  BulletShape out;
  out.storage_ = std::make_unique<BulletShape::Storage>();
  BulletShape::Storage& st = *out.storage_;
  switch (s.type) {
    case ShapeType::Box: {
      auto b = std::make_unique<btBoxShape>(bt(s.halfExtents));
      // btBoxShape keeps its outer size when the margin changes; Bullet's own safe-margin
      // rule (at most a tenth of the smallest half extent) is kept.
      b->setMargin(std::min(s.margin, 0.1f * s.halfExtents.minCoeff()));
      st.shape = std::move(b);
      break;
    }
    case ShapeType::Sphere:
      st.shape = std::make_unique<btSphereShape>(s.radius);
      break;
    case ShapeType::Capsule: {
      const float h = 2.0f * s.halfHeight;
      if (s.axis == 0)
        st.shape = std::make_unique<btCapsuleShapeX>(s.radius, h);
      else if (s.axis == 1)
        st.shape = std::make_unique<btCapsuleShape>(s.radius, h);
      else
        st.shape = std::make_unique<btCapsuleShapeZ>(s.radius, h);
      break;
    }
    case ShapeType::Cylinder: {
      Vec3 he = Vec3::Constant(s.radius);
      he[s.axis] = s.halfHeight;
      std::unique_ptr<btCylinderShape> c;
      if (s.axis == 0)
        c = std::make_unique<btCylinderShapeX>(bt(he));
      else if (s.axis == 1)
        c = std::make_unique<btCylinderShape>(bt(he));
      else
        c = std::make_unique<btCylinderShapeZ>(bt(he));
      c->setMargin(std::min(s.margin, 0.1f * he.minCoeff()));
      st.shape = std::move(c);
      break;
    }
    case ShapeType::Cone: {
      const float h = 2.0f * s.halfHeight;
      std::unique_ptr<btConeShape> c;
      if (s.axis == 0)
        c = std::make_unique<btConeShapeX>(s.radius, h);
      else if (s.axis == 1)
        c = std::make_unique<btConeShape>(s.radius, h);
      else
        c = std::make_unique<btConeShapeZ>(s.radius, h);
      c->setMargin(s.margin);
      st.shape = std::move(c);
      break;
    }
    case ShapeType::ConvexHull: {
      auto h = std::make_unique<btConvexHullShape>();
      for (const Vec3& p : s.points) h->addPoint(bt(p), false);
      h->setMargin(s.margin);
      h->recalcLocalAabb();
      st.shape = std::move(h);
      break;
    }
    case ShapeType::Compound: {
      auto c = std::make_unique<btCompoundShape>(true, int(s.children.size()));
      for (const ShapeChild& ch : s.children) {
        st.children.push_back(makeBulletShape(ch.shape));
        c->addChildShape(btTransform(bt(ch.pose.orientation), bt(ch.pose.position)),
                         st.children.back().get());
      }
      c->setMargin(s.margin);
      st.shape = std::move(c);
      break;
    }
    case ShapeType::TriangleMesh: {
      for (const Vec3& p : s.points) st.vertices.insert(st.vertices.end(), {p.x(), p.y(), p.z()});
      for (const auto& t : s.triangles)
        st.indices.insert(st.indices.end(), {int(t[0]), int(t[1]), int(t[2])});
      st.mesh = std::make_unique<btTriangleIndexVertexArray>(
          int(s.triangles.size()), st.indices.data(), int(3 * sizeof(int)), int(s.points.size()),
          st.vertices.data(), int(3 * sizeof(btScalar)));
      auto g = std::make_unique<btGImpactMeshShape>(st.mesh.get());
      g->setMargin(s.margin);
      g->updateBound();
      st.shape = std::move(g);
      break;
    }
  }
  return out;
}

namespace {

void readMesh(const btStridingMeshInterface& mi, ShapeDesc& s) {
  for (int part = 0; part < mi.getNumSubParts(); ++part) {
    const unsigned char* verts = nullptr;
    const unsigned char* idx = nullptr;
    int numVerts = 0, vstride = 0, istride = 0, numFaces = 0;
    PHY_ScalarType vtype, itype;
    mi.getLockedReadOnlyVertexIndexBase(&verts, numVerts, vtype, vstride, &idx, istride, numFaces,
                                        itype, part);
    const std::uint32_t base = std::uint32_t(s.points.size());
    for (int i = 0; i < numVerts; ++i) {
      if (vtype == PHY_FLOAT) {
        const float* p = reinterpret_cast<const float*>(verts + std::ptrdiff_t(i) * vstride);
        s.points.emplace_back(p[0], p[1], p[2]);
      } else {
        const double* p = reinterpret_cast<const double*>(verts + std::ptrdiff_t(i) * vstride);
        s.points.emplace_back(float(p[0]), float(p[1]), float(p[2]));
      }
    }
    for (int f = 0; f < numFaces; ++f) {
      std::array<std::uint32_t, 3> t{};
      for (int k = 0; k < 3; ++k) {
        if (itype == PHY_INTEGER)
          t[k] = std::uint32_t(reinterpret_cast<const int*>(idx + std::ptrdiff_t(f) * istride)[k]);
        else if (itype == PHY_SHORT)
          t[k] = reinterpret_cast<const unsigned short*>(idx + std::ptrdiff_t(f) * istride)[k];
        else
          t[k] = reinterpret_cast<const unsigned char*>(idx + std::ptrdiff_t(f) * istride)[k];
        t[k] += base;
      }
      s.triangles.push_back(t);
    }
    mi.unLockReadOnlyVertexBase(part);
  }
}

}  // namespace

ShapeDesc shapeFromBullet(const btCollisionShape& shape) {
  const btVector3 scale = shape.getLocalScaling();
  if ((scale - btVector3(1, 1, 1)).length() > 1e-6f)
    fail("shapeFromBullet: local scaling (", scale.x(), ", ", scale.y(), ", ", scale.z(),
         ") is not supported; bake the scale into the shape's dimensions");
  ShapeDesc s;
  s.margin = shape.getMargin();
  switch (shape.getShapeType()) {
    case BOX_SHAPE_PROXYTYPE:
      s.type = ShapeType::Box;
      s.halfExtents = fromBt(static_cast<const btBoxShape&>(shape).getHalfExtentsWithMargin());
      return s;
    case SPHERE_SHAPE_PROXYTYPE:
      s.type = ShapeType::Sphere;
      s.radius = static_cast<const btSphereShape&>(shape).getRadius();
      return s;
    case CAPSULE_SHAPE_PROXYTYPE: {
      const auto& c = static_cast<const btCapsuleShape&>(shape);
      s.type = ShapeType::Capsule;
      s.radius = c.getRadius();
      s.halfHeight = c.getHalfHeight();
      s.axis = c.getUpAxis();
      return s;
    }
    case CYLINDER_SHAPE_PROXYTYPE: {
      const auto& c = static_cast<const btCylinderShape&>(shape);
      s.type = ShapeType::Cylinder;
      s.axis = c.getUpAxis();
      const btVector3 he = c.getHalfExtentsWithMargin();
      s.radius = he[(s.axis + 1) % 3];
      s.halfHeight = he[s.axis];
      return s;
    }
    case CONE_SHAPE_PROXYTYPE: {
      const auto& c = static_cast<const btConeShape&>(shape);
      s.type = ShapeType::Cone;
      s.radius = c.getRadius();
      s.halfHeight = 0.5f * c.getHeight();
      s.axis = c.getConeUpIndex();
      return s;
    }
    case CONVEX_HULL_SHAPE_PROXYTYPE: {
      const auto& h = static_cast<const btConvexHullShape&>(shape);
      s.type = ShapeType::ConvexHull;
      for (int i = 0; i < h.getNumPoints(); ++i)
        s.points.push_back(fromBt(h.getUnscaledPoints()[i]));
      return s;
    }
    case COMPOUND_SHAPE_PROXYTYPE: {
      const auto& c = static_cast<const btCompoundShape&>(shape);
      s.type = ShapeType::Compound;
      for (int i = 0; i < c.getNumChildShapes(); ++i) {
        const btTransform& t = c.getChildTransform(i);
        s.children.push_back({Pose{fromBt(t.getOrigin()), fromBt(t.getRotation())},
                              shapeFromBullet(*c.getChildShape(i))});
      }
      return s;
    }
    case GIMPACT_SHAPE_PROXYTYPE: {
      const auto& g = static_cast<const btGImpactShapeInterface&>(shape);
      if (g.getGImpactShapeType() != CONST_GIMPACT_TRIMESH_SHAPE)
        fail("shapeFromBullet: only btGImpactMeshShape of the GImpact shapes is supported");
      s.type = ShapeType::TriangleMesh;
      readMesh(*static_cast<const btGImpactMeshShape&>(shape).getMeshInterface(), s);
      return s;
    }
    case TRIANGLE_MESH_SHAPE_PROXYTYPE: {
      s.type = ShapeType::TriangleMesh;
      readMesh(*static_cast<const btTriangleMeshShape&>(shape).getMeshInterface(), s);
      return s;
    }
    default:
      break;
  }
  fail("shapeFromBullet: unsupported Bullet shape type ", shape.getShapeType(), " (",
       shape.getName(), ")");
}

Vec3 bulletLocalInertia(const ShapeDesc& s, float mass) {
  if (!(std::isfinite(mass) && mass > 0.0f))
    fail("bulletLocalInertia: mass must be finite and > 0, got ", mass);
  const BulletShape b = makeBulletShape(s);
  btVector3 inertia(0, 0, 0);
  b.get()->calculateLocalInertia(mass, inertia);
  return fromBt(inertia);
}

RigidState rigidStateFromBullet(const btRigidBody& body) {
  const btScalar invMass = body.getInvMass();
  if (!(invMass > 0.0f) || !std::isfinite(invMass))
    fail("rigidStateFromBullet: the body's inverse mass is ", invMass,
         " (static or kinematic bodies have no particle cluster)");
  RigidState s;
  s.mass = 1.0f / invMass;
  // What the body really uses: Bullet stores the inverse diagonal; getLocalInertia inverts it.
  s.inertia = fromBt(body.getLocalInertia());
  const btTransform& t = body.getCenterOfMassTransform();
  s.position = fromBt(t.getOrigin());
  s.orientation = fromBt(t.getRotation()).normalized();
  s.linearVelocity = fromBt(body.getLinearVelocity());
  s.angularVelocity = fromBt(body.getAngularVelocity());
  validate(s);
  return s;
}

void applyRigidState(const RigidState& s, btRigidBody& body) {
  validate(s);
  body.setMassProps(s.mass, bt(s.inertia));
  body.updateInertiaTensor();
  const btTransform t(bt(s.orientation.normalized()), bt(s.position));
  body.setCenterOfMassTransform(t);
  body.setInterpolationWorldTransform(t);
  if (body.getMotionState()) body.getMotionState()->setWorldTransform(t);
  body.setLinearVelocity(bt(s.linearVelocity));
  body.setAngularVelocity(bt(s.angularVelocity));
  body.setInterpolationLinearVelocity(bt(s.linearVelocity));
  body.setInterpolationAngularVelocity(bt(s.angularVelocity));
  body.activate(true);
}

}  // namespace chimera::bridge
