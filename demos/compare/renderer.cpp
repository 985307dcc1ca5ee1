// Renderer: every object is an instance (model matrix + colour) of one of five unit meshes,
// drawn with one instanced call per mesh; Lambert shading with a hemisphere ambient term, and a
// checkerboard on the ground so motion reads in still frames.
#include "renderer.h"

#include "body_mesh.h"
#include "draw_list.h"

#include <chimera/pbd/error.h>

#define GL_GLEXT_PROTOTYPES
#include <GL/gl.h>
#include <GL/glext.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>
#include <unordered_map>
#include <vector>

namespace chimera::compare {
namespace {

using Mat4 = Eigen::Matrix4f;

const char* kVertex = R"(#version 330 core
layout(location = 0) in vec3 position;
layout(location = 1) in vec3 normal;
layout(location = 2) in vec4 m0;
layout(location = 3) in vec4 m1;
layout(location = 4) in vec4 m2;
layout(location = 5) in vec4 m3;
layout(location = 6) in vec4 color;
layout(location = 7) in vec4 style;
uniform mat4 viewProjection;
out vec3 worldNormal;
out vec3 worldPosition;
out vec4 baseColor;
flat out float stripes;
void main() {
  mat4 model = mat4(m0, m1, m2, m3);
  vec4 w = model * vec4(position, 1.0);
  worldPosition = w.xyz;
  worldNormal = normalize(transpose(inverse(mat3(model))) * normal);
  baseColor = color;
  stripes = style.x;
  gl_Position = viewProjection * w;
}
)";

const char* kFragment = R"(#version 330 core
in vec3 worldNormal;
in vec3 worldPosition;
in vec4 baseColor;
flat in float stripes;
uniform int checker;
out vec4 fragColor;
void main() {
  vec3 n = normalize(worldNormal);
  vec3 l = normalize(vec3(0.45, 0.8, 0.35));
  vec3 c = baseColor.rgb;
  if (checker == 1) {
    float k = mod(floor(worldPosition.x * 2.0) + floor(worldPosition.z * 2.0), 2.0);
    c *= mix(0.85, 1.0, k);
  }
  // Bodies in the Particles representation: light diagonal stripes in screen space (12 pixels,
  // 6 after the 2 x 2 downsampling), readable at any size and in grey.
  if (stripes > 0.5 && mod(floor((gl_FragCoord.x + gl_FragCoord.y) / 6.0), 2.0) > 0.5)
    c = mix(c, vec3(1.0), 0.45);
  float diffuse = max(dot(n, l), 0.0);
  float hemi = 0.5 + 0.5 * n.y;
  vec3 lit = c * (0.25 + 0.2 * hemi + 0.65 * diffuse);
  fragColor = vec4(pow(lit, vec3(1.0 / 2.2)), baseColor.a);
}
)";

struct Vertex {
  float p[3], n[3];
};

struct Mesh {
  GLuint vao = 0, vbo = 0, instances = 0;
  GLsizei count = 0;
};

struct Instance {
  float model[16];
  float color[4];
  float style[4];  // x: stripes (Particles)
};

enum MeshKind { kCube, kSphere, kCylinder, kCone, kQuad, kMeshCount };

void push(std::vector<Vertex>& v, const Vec3& p, const Vec3& n) {
  v.push_back({{p.x(), p.y(), p.z()}, {n.x(), n.y(), n.z()}});
}

std::vector<Vertex> cube() {
  std::vector<Vertex> v;
  for (int axis = 0; axis < 3; ++axis)
    for (float s : {-1.0f, 1.0f}) {
      Vec3 n = Vec3::Zero();
      n[axis] = s;
      const Vec3 u = Vec3::Unit((axis + 1) % 3), w = Vec3::Unit((axis + 2) % 3);
      const Vec3 c[4] = {n - u - w, n + u - w, n + u + w, n - u + w};
      const int order[6] = {0, 1, 2, 0, 2, 3};
      const int flipped[6] = {0, 2, 1, 0, 3, 2};
      for (int k = 0; k < 6; ++k) push(v, c[s > 0 ? order[k] : flipped[k]], n);
    }
  return v;
}

std::vector<Vertex> sphere(int slices = 20, int stacks = 12) {
  std::vector<Vertex> v;
  const float pi = std::numbers::pi_v<float>;
  auto at = [&](int i, int j) {
    const float t = pi * float(j) / float(stacks), p = 2.0f * pi * float(i) / float(slices);
    return Vec3(std::sin(t) * std::cos(p), std::cos(t), std::sin(t) * std::sin(p));
  };
  for (int j = 0; j < stacks; ++j)
    for (int i = 0; i < slices; ++i) {
      const Vec3 a = at(i, j), b = at(i + 1, j), c = at(i + 1, j + 1), d = at(i, j + 1);
      for (const Vec3& p : {a, b, c, a, c, d}) push(v, p, p);
    }
  return v;
}

// Unit radius, y in [-1, 1]; `apex`: a cone with its tip at +1.
std::vector<Vertex> cylinder(bool apex, int slices = 24) {
  std::vector<Vertex> v;
  const float pi = std::numbers::pi_v<float>;
  for (int i = 0; i < slices; ++i) {
    const float a0 = 2 * pi * float(i) / float(slices), a1 = 2 * pi * float(i + 1) / float(slices);
    const Vec3 r0(std::cos(a0), 0, std::sin(a0)), r1(std::cos(a1), 0, std::sin(a1));
    const Vec3 top0 = apex ? Vec3(0, 1, 0) : Vec3(r0 + Vec3::UnitY());
    const Vec3 top1 = apex ? Vec3(0, 1, 0) : Vec3(r1 + Vec3::UnitY());
    const Vec3 n0 = apex ? Vec3(r0.x(), 0.5f, r0.z()).normalized() : r0;
    const Vec3 n1 = apex ? Vec3(r1.x(), 0.5f, r1.z()).normalized() : r1;
    const Vec3 b0 = r0 - Vec3::UnitY(), b1 = r1 - Vec3::UnitY();
    push(v, b0, n0), push(v, top1, n1), push(v, b1, n1);
    push(v, b0, n0), push(v, top0, n0), push(v, top1, n1);
    push(v, Vec3(0, -1, 0), -Vec3::UnitY()), push(v, b0, -Vec3::UnitY()),
        push(v, b1, -Vec3::UnitY());
    if (!apex)
      push(v, Vec3(0, 1, 0), Vec3::UnitY()), push(v, top1, Vec3::UnitY()),
          push(v, top0, Vec3::UnitY());
  }
  return v;
}

std::vector<Vertex> quad() {
  std::vector<Vertex> v;
  const Vec3 n = Vec3::UnitY();
  for (const Vec3& p : {Vec3(-1, 0, -1), Vec3(1, 0, 1), Vec3(1, 0, -1), Vec3(-1, 0, -1),
                        Vec3(-1, 0, 1), Vec3(1, 0, 1)})
    push(v, p, n);
  return v;
}

GLuint compile(GLenum type, const char* source) {
  const GLuint s = glCreateShader(type);
  glShaderSource(s, 1, &source, nullptr);
  glCompileShader(s);
  GLint ok = 0;
  glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    char log[2048];
    glGetShaderInfoLog(s, sizeof log, nullptr, log);
    throw Error(std::string("renderer: shader compile failed: ") + log);
  }
  return s;
}

Mat4 model(const Pose& pose, const Vec3& scale, const Quat& local = Quat::Identity(),
           const Vec3& offset = Vec3::Zero()) {
  Mat4 m = Mat4::Identity();
  const Quat q = pose.orientation * local;
  m.block<3, 3>(0, 0) = q.toRotationMatrix() * scale.asDiagonal();
  m.block<3, 1>(0, 3) = pose.position + pose.orientation * offset;
  return m;
}

// Rotation taking +Y to the shape axis.
Quat axisRotation(int axis) {
  const float h = 0.5f * std::numbers::pi_v<float>;
  if (axis == 0) return Quat(Eigen::AngleAxisf(-h, Vec3::UnitZ()));
  if (axis == 2) return Quat(Eigen::AngleAxisf(h, Vec3::UnitX()));
  return Quat::Identity();
}

}  // namespace

struct Renderer::Impl {
  GLuint program = 0;
  GLint viewProjection = -1, checker = -1;
  Mesh meshes[kMeshCount];
  std::vector<Instance> batches[kMeshCount];
  Mesh dynamic;  // skinned meshes: one upload and one draw per body
  struct Skinned {
    std::vector<Vertex> vertices;
    std::array<float, 3> color;
    float stripes = 0.0f;
    bool solid = false;  // a rigid body's mesh: never translucent
  };
  float stripes = 0.0f;  // style of what add() and addSkinned() queue next
  std::vector<Skinned> skinned;
  std::size_t skinnedCount = 0;
  // Meshes of hull and triangle-mesh shapes (body frame), by the shape's content: fragments
  // keep their shape for life, so each hull is computed once.
  std::unordered_map<std::uint64_t, TriangleMesh> shapeMeshes;

  const TriangleMesh& meshOf(const bridge::ShapeDesc& s) {
    std::uint64_t h = 1469598103934665603ull;  // FNV-1a over the type, margin and points
    auto mix = [&h](const void* data, std::size_t n) {
      for (std::size_t i = 0; i < n; ++i) {
        h ^= static_cast<const unsigned char*>(data)[i];
        h *= 1099511628211ull;
      }
    };
    mix(&s.type, sizeof(s.type));
    mix(&s.margin, sizeof(s.margin));
    for (const Vec3& p : s.points) mix(p.data(), 3 * sizeof(float));
    for (const auto& t : s.triangles) mix(t.data(), sizeof(t));
    if (shapeMeshes.size() > 4096) shapeMeshes.clear();  // bounded: a long viewer session
    auto it = shapeMeshes.find(h);
    if (it == shapeMeshes.end()) it = shapeMeshes.emplace(h, shapeMesh(s)).first;
    return it->second;
  }

  // Flat-shaded triangle soup of a world-space mesh, queued for drawSkinned.
  void addSkinned(const TriangleMesh& m, const std::array<float, 3>& c, bool solid = false) {
    if (skinnedCount == skinned.size()) skinned.emplace_back();
    Skinned& s = skinned[skinnedCount++];
    s.color = c;
    s.stripes = stripes;
    s.solid = solid;
    s.vertices.clear();
    for (const auto& t : m.triangles) {
      const Vec3 &a = m.vertices[t[0]], &b = m.vertices[t[1]], &d = m.vertices[t[2]];
      const Vec3 n = (b - a).cross(d - a);
      const float len = n.norm();
      if (!(len > 0.0f)) continue;
      for (const Vec3* p : {&a, &b, &d}) push(s.vertices, *p, n / len);
    }
  }

  // Draws the queued meshes that are `solid` (opaque) or the others (at `alpha`); the queue is
  // emptied after the pass of the non-solid ones.
  void drawSkinned(float alpha, bool solid) {
    if (skinnedCount == 0) return;
    glBindVertexArray(dynamic.vao);
    for (std::size_t k = 0; k < skinnedCount; ++k) {
      const Skinned& s = skinned[k];
      if (s.solid != solid) continue;
      glBindBuffer(GL_ARRAY_BUFFER, dynamic.vbo);
      glBufferData(GL_ARRAY_BUFFER, GLsizeiptr(s.vertices.size() * sizeof(Vertex)),
                   s.vertices.data(), GL_STREAM_DRAW);
      Instance i;
      Eigen::Map<Mat4>(i.model) = Mat4::Identity();
      i.color[0] = s.color[0], i.color[1] = s.color[1], i.color[2] = s.color[2], i.color[3] = alpha;
      i.style[0] = s.stripes, i.style[1] = i.style[2] = i.style[3] = 0.0f;
      glBindBuffer(GL_ARRAY_BUFFER, dynamic.instances);
      glBufferData(GL_ARRAY_BUFFER, GLsizeiptr(sizeof(Instance)), &i, GL_STREAM_DRAW);
      glDrawArraysInstanced(GL_TRIANGLES, 0, GLsizei(s.vertices.size()), 1);
    }
    if (!solid) skinnedCount = 0;
  }

  void add(MeshKind k, const Mat4& m, const std::array<float, 3>& c, float alpha = 1.0f) {
    Instance i;
    Eigen::Map<Mat4>(i.model) = m;
    i.color[0] = c[0], i.color[1] = c[1], i.color[2] = c[2], i.color[3] = alpha;
    i.style[0] = stripes, i.style[1] = i.style[2] = i.style[3] = 0.0f;
    batches[k].push_back(i);
  }

  void addShape(const bridge::ShapeDesc& s, const Pose& pose, const std::array<float, 3>& c) {
    using bridge::ShapeType;
    switch (s.type) {
      case ShapeType::Box:
        add(kCube, model(pose, s.halfExtents), c);
        break;
      case ShapeType::Sphere:
        add(kSphere, model(pose, Vec3::Constant(s.radius)), c);
        break;
      case ShapeType::Capsule: {
        const Quat q = axisRotation(s.axis);
        add(kCylinder, model(pose, Vec3(s.radius, s.halfHeight, s.radius), q), c);
        for (float sign : {-1.0f, 1.0f})
          add(kSphere,
              model(pose, Vec3::Constant(s.radius), q, sign * s.halfHeight * Vec3::Unit(s.axis)),
              c);
        break;
      }
      case ShapeType::Cylinder:
        add(kCylinder, model(pose, Vec3(s.radius, s.halfHeight, s.radius), axisRotation(s.axis)),
            c);
        break;
      case ShapeType::Cone:
        add(kCone, model(pose, Vec3(s.radius, s.halfHeight, s.radius), axisRotation(s.axis)), c);
        break;
      case ShapeType::ConvexHull:
      case ShapeType::TriangleMesh:
        // Fragments are hulls of their particles with margin = particle radius: drawn as those
        // hulls, flat faces (shapeMesh), like the collision surface Bullet has.
        addSkinned(posed(meshOf(s), pose), c, true);
        break;
      case ShapeType::Compound:
        if (isFlatFragment(s)) {  // the hull of its spheres, flat faces, like hull fragments
          addSkinned(posed(meshOf(s), pose), c, true);
          break;
        }
        for (const bridge::ShapeChild& child : s.children) {
          Pose p;
          p.position = pose.position + pose.orientation * child.pose.position;
          p.orientation = pose.orientation * child.pose.orientation;
          addShape(child.shape, p, c);
        }
        break;
    }
  }

  void flush(MeshKind k) {
    if (batches[k].empty()) return;
    glBindVertexArray(meshes[k].vao);
    glBindBuffer(GL_ARRAY_BUFFER, meshes[k].instances);
    glBufferData(GL_ARRAY_BUFFER, GLsizeiptr(batches[k].size() * sizeof(Instance)),
                 batches[k].data(), GL_STREAM_DRAW);
    glDrawArraysInstanced(GL_TRIANGLES, 0, meshes[k].count, GLsizei(batches[k].size()));
    batches[k].clear();
  }
};

Renderer::Renderer() : impl_(std::make_unique<Impl>()) {
  const GLuint vs = compile(GL_VERTEX_SHADER, kVertex), fs = compile(GL_FRAGMENT_SHADER, kFragment);
  impl_->program = glCreateProgram();
  glAttachShader(impl_->program, vs);
  glAttachShader(impl_->program, fs);
  glLinkProgram(impl_->program);
  glDeleteShader(vs);
  glDeleteShader(fs);
  GLint ok = 0;
  glGetProgramiv(impl_->program, GL_LINK_STATUS, &ok);
  if (!ok) throw Error("renderer: shader link failed");
  impl_->viewProjection = glGetUniformLocation(impl_->program, "viewProjection");
  impl_->checker = glGetUniformLocation(impl_->program, "checker");
  const std::vector<Vertex> data[kMeshCount] = {cube(), sphere(), cylinder(false), cylinder(true),
                                                quad()};
  for (int k = 0; k <= kMeshCount; ++k) {
    Mesh& m = k < kMeshCount ? impl_->meshes[k] : impl_->dynamic;
    const std::vector<Vertex> none;
    const std::vector<Vertex>& mesh = k < kMeshCount ? data[k] : none;
    glGenVertexArrays(1, &m.vao);
    glBindVertexArray(m.vao);
    glGenBuffers(1, &m.vbo);
    glBindBuffer(GL_ARRAY_BUFFER, m.vbo);
    glBufferData(GL_ARRAY_BUFFER, GLsizeiptr(mesh.size() * sizeof(Vertex)), mesh.data(),
                 GL_STATIC_DRAW);
    glEnableVertexAttribArray(0);
    glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, sizeof(Vertex), nullptr);
    glEnableVertexAttribArray(1);
    glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, sizeof(Vertex),
                          reinterpret_cast<void*>(3 * sizeof(float)));
    glGenBuffers(1, &m.instances);
    glBindBuffer(GL_ARRAY_BUFFER, m.instances);
    for (int c = 0; c < 6; ++c) {
      glEnableVertexAttribArray(GLuint(2 + c));
      glVertexAttribPointer(GLuint(2 + c), 4, GL_FLOAT, GL_FALSE, sizeof(Instance),
                            reinterpret_cast<void*>(std::size_t(c) * 4 * sizeof(float)));
      glVertexAttribDivisor(GLuint(2 + c), 1);
    }
    m.count = GLsizei(mesh.size());
  }
  glBindVertexArray(0);
}

Renderer::~Renderer() {
  for (Mesh* m : {&impl_->meshes[0], &impl_->meshes[1], &impl_->meshes[2], &impl_->meshes[3],
                  &impl_->meshes[4], &impl_->dynamic}) {
    glDeleteBuffers(1, &m->vbo);
    glDeleteBuffers(1, &m->instances);
    glDeleteVertexArrays(1, &m->vao);
  }
  glDeleteProgram(impl_->program);
}

void Renderer::draw(const DrawList& list, int width, int height, const scenes::CameraDesc* camera,
                    int x, int y) {
  Impl& r = *impl_;
  glViewport(x, y, width, height);
  glScissor(x, y, width, height);
  glEnable(GL_SCISSOR_TEST);
  glClearColor(0.78f, 0.84f, 0.9f, 1.0f);
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  glDisable(GL_SCISSOR_TEST);
  glEnable(GL_DEPTH_TEST);
  glEnable(GL_CULL_FACE);
  glUseProgram(r.program);
  const Mat4 vp = viewProjection(camera ? *camera : list.camera, float(width) / float(height));
  glUniformMatrix4fv(r.viewProjection, 1, GL_FALSE, vp.data());

  // Ground planes, checkered.
  glUniform1i(r.checker, 1);
  for (const DrawList::Plane& s : list.planes) {
    Pose p;
    p.orientation = Quat::FromTwoVectors(Vec3::UnitY(), s.normal);
    p.position = s.normal * s.offset;
    r.add(kQuad, model(p, Vec3::Constant(30.0f)), {0.62f, 0.62f, 0.6f});
  }
  r.flush(kQuad);
  glUniform1i(r.checker, 0);
  for (const DrawList::Box& s : list.boxes)
    r.add(kCube, model(s.pose, s.halfExtents), {0.55f, 0.55f, 0.58f});

  for (const DrawItem& item : list.bodies) {
    const std::array<float, 3>& c = item.color;
    r.stripes = item.representation == Representation::Particles ? 1.0f : 0.0f;
    if (item.representation == Representation::Particles) {
      // The mesh lighter than the body's colour (flat faces wash out more than spheres).
      if (!item.skin.empty())
        r.addSkinned(item.skin, {0.3f + 0.7f * c[0], 0.3f + 0.7f * c[1], 0.3f + 0.7f * c[2]});
      // Particles a little lighter than the body's colour, so both representations read.
      const std::array<float, 3> lc = {0.5f + 0.5f * c[0], 0.5f + 0.5f * c[1], 0.5f + 0.5f * c[2]};
      for (const DrawSphere& s : item.spheres) {
        Pose p;
        p.position = s.centre;
        r.add(kSphere, model(p, Vec3::Constant(s.radius)), lc);
      }
    } else {
      r.addShape(item.shape, item.pose, c);
    }
  }
  r.stripes = 0.0f;
  for (const DrawSphere& s : list.freeParticles) {
    Pose p;
    p.position = s.centre;
    r.add(kSphere, model(p, Vec3::Constant(s.radius)), {0.25f, 0.25f, 0.25f});
  }
  for (int k = 0; k < kMeshCount; ++k) r.flush(MeshKind(k));
  r.drawSkinned(1.0f, true);
  if (list.translucentSkins) {
    // Over the spheres, translucent, so both read.
    glEnable(GL_BLEND);
    glBlendFunc(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA);
    glDepthMask(GL_FALSE);
    r.drawSkinned(0.45f, false);
    glDepthMask(GL_TRUE);
    glDisable(GL_BLEND);
  } else {
    r.drawSkinned(1.0f, false);
  }

  // The region of interest, translucent, last.
  if (list.region) {
    glEnable(GL_BLEND);
    glBlendFunc(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA);
    glDepthMask(GL_FALSE);
    Pose p;
    p.position = list.region->centre;
    r.add(kSphere, model(p, Vec3::Constant(list.region->radius)), {0.3f, 0.8f, 0.3f}, 0.18f);
    r.flush(kSphere);
    glDepthMask(GL_TRUE);
    glDisable(GL_BLEND);
  }
  glBindVertexArray(0);
}

}  // namespace chimera::compare
