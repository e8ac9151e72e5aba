// The `embree` render backend: the scene's world as Embree geometry — spheres analytic
// (RTC_GEOMETRY_TYPE_SPHERE_POINT), other primitives as their tessellations (core/tessellate.h,
// each with a Hausdorff bound), a plane as a large square — in one RTC_SCENE_FLAG_ROBUST scene.
// The first hit of a union is the first hit over its parts, so a union of primitives is exact;
// any other object (CSG, blends, offsets) is OpenVDB's level-set mesh of its reference SDF
// (oracles/openvdb/level_set.h). Shading is core/render.h's shade() with Embree's normal (the sphere's
// exact normal; interpolated corner normals on meshes); hard shadows are occlusion rays from the
// same offset origin as the sphere tracers; soft shadows and ambient occlusion are refused.
#include <embree3/rtcore.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <chrono>
#include <cmath>
#include <stdexcept>

#include "core/tessellate.h"
#include "oracles/embree/embree.h"
#include "oracles/openvdb/level_set.h"
#include "reference/raymarch/raymarch.h"

namespace softmarch::embree {
namespace {

class EmbreeRenderer final : public Renderer {
 public:
  EmbreeRenderer(const Scene& scene, std::vector<SceneObjectMesh> objects) : scene_(scene), objects_(std::move(objects)) {
    device_ = rtcNewDevice(nullptr);
    if (!device_) throw std::runtime_error("Embree: rtcNewDevice failed");
    rtc_ = rtcNewScene(device_);
    rtcSetSceneFlags(rtc_, RTC_SCENE_FLAG_ROBUST);
    rtcSetSceneBuildQuality(rtc_, RTC_BUILD_QUALITY_HIGH);
    for (const SceneObjectMesh& o : objects_) {
      RTCGeometry g;
      if (o.analytic_sphere) {
        g = rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_SPHERE_POINT);
        auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT4, 4 * sizeof(float), 1));
        for (int k = 0; k < 4; ++k) v[k] = static_cast<float>(o.sphere[k]);
      } else {
        g = rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_TRIANGLE);
        auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                              3 * sizeof(float), o.mesh.vertices.size()));
        for (std::size_t i = 0; i < o.mesh.vertices.size(); ++i)
          for (int k = 0; k < 3; ++k) v[3 * i + k] = static_cast<float>(o.mesh.vertices[i][k]);
        auto* ix = static_cast<unsigned*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                                  3 * sizeof(unsigned), o.mesh.triangles.size()));
        for (std::size_t t = 0; t < o.mesh.triangles.size(); ++t)
          for (int k = 0; k < 3; ++k) ix[3 * t + k] = static_cast<unsigned>(o.mesh.triangles[t][static_cast<std::size_t>(k)]);
      }
      rtcCommitGeometry(g);
      rtcAttachGeometry(rtc_, g);  // geometry IDs are 0, 1, ... in object order
      rtcReleaseGeometry(g);
    }
    rtcCommitScene(rtc_);
  }
  ~EmbreeRenderer() override {
    rtcReleaseScene(rtc_);
    rtcReleaseDevice(device_);
  }
  EmbreeRenderer(const EmbreeRenderer&) = delete;
  EmbreeRenderer& operator=(const EmbreeRenderer&) = delete;

  RenderResult render(const Camera& camera, const RenderOptions& opts) const override;

 private:
  // First hit along o + t d, t in [0, tfar]; sets the unit normal facing the ray. -1 for a miss.
  int intersect(const Vec3d& o, const Vec3d& d, double tfar, double* t, Vec3d* n) const;
  bool occluded(const Vec3d& o, const Vec3d& d, double tfar) const;

  Scene scene_;
  std::vector<SceneObjectMesh> objects_;
  RTCDevice device_ = nullptr;
  RTCScene rtc_ = nullptr;
};

int EmbreeRenderer::intersect(const Vec3d& o, const Vec3d& d, double tfar, double* t, Vec3d* n) const {
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  RTCRayHit rh{};
  rh.ray.org_x = static_cast<float>(o.x());
  rh.ray.org_y = static_cast<float>(o.y());
  rh.ray.org_z = static_cast<float>(o.z());
  rh.ray.dir_x = static_cast<float>(d.x());
  rh.ray.dir_y = static_cast<float>(d.y());
  rh.ray.dir_z = static_cast<float>(d.z());
  rh.ray.tnear = 0.0f;
  rh.ray.tfar = static_cast<float>(tfar);
  rh.ray.mask = 0xFFFFFFFFu;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(rtc_, &ctx, &rh);
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return -1;
  *t = rh.ray.tfar;
  const SceneObjectMesh& ob = objects_[rh.hit.geomID];
  Vec3d nn;
  if (ob.analytic_sphere) {
    nn = (o + *t * d - ob.sphere.head<3>());
  } else {
    const std::size_t c = 3 * static_cast<std::size_t>(rh.hit.primID);
    const double u = rh.hit.u, v = rh.hit.v;  // barycentrics of corners 1 and 2
    nn = (1 - u - v) * ob.normals[c] + u * ob.normals[c + 1] + v * ob.normals[c + 2];
  }
  nn.normalize();
  if (nn.dot(d) > 0) nn = -nn;  // seen from inside (a camera inside an object)
  *n = nn;
  return static_cast<int>(rh.hit.geomID);
}

bool EmbreeRenderer::occluded(const Vec3d& o, const Vec3d& d, double tfar) const {
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  RTCRay r{};
  r.org_x = static_cast<float>(o.x());
  r.org_y = static_cast<float>(o.y());
  r.org_z = static_cast<float>(o.z());
  r.dir_x = static_cast<float>(d.x());
  r.dir_y = static_cast<float>(d.y());
  r.dir_z = static_cast<float>(d.z());
  r.tnear = 0.0f;
  r.tfar = static_cast<float>(tfar);
  r.mask = 0xFFFFFFFFu;
  rtcOccluded1(rtc_, &ctx, &r);
  return r.tfar < 0;  // Embree sets tfar = −inf when occluded
}

RenderResult EmbreeRenderer::render(const Camera& camera, const RenderOptions& opts) const {
  const auto start = std::chrono::steady_clock::now();
  const int W = render_width(camera, opts), H = render_height(camera, opts);
  const int s = scene_.render.supersample;
  const RenderSettings& rs = scene_.render;
  const CameraFrame fr(camera, W, H);
  RenderResult out;
  out.depth = Image(W, H, 1, std::numeric_limits<float>::infinity());
  Image big(W * s, H * s, 3);
  tbb::task_arena arena(opts.threads > 0 ? opts.threads : tbb::task_arena::automatic);
  auto pass = [&](int ss, bool shade_it, Image* color, Image* depth, Image* normal) {
    const int Wb = W * ss, Hb = H * ss;
    std::vector<RenderStats> rows(static_cast<std::size_t>(Hb));
    arena.execute([&] {
      tbb::parallel_for(0, Hb, [&](int J) {
        RenderStats& st = rows[static_cast<std::size_t>(J)];
        std::vector<double> shadow_scratch;
        for (int I = 0; I < Wb; ++I) {
          const Vec3d d = fr.direction((I + 0.5) / ss, (J + 0.5) / ss);
          ++st.rays;
          double t = kInf;
          Vec3d n;
          const int g = intersect(camera.eye, d, rs.max_distance, &t, &n);
          Vec3d c = rs.background;
          if (g < 0) {
            ++st.misses;
          } else {
            ++st.hits;
            if (normal)
              for (int k = 0; k < 3; ++k) normal->at(I, J, k) = static_cast<float>(n[k]);
            if (shade_it) {
              ShadePoint sp{camera.eye + t * d, n, d, objects_[static_cast<std::size_t>(g)].color, 1.0};
              std::vector<double>& shadow = shadow_scratch;
              shadow.assign(scene_.lights.size(), 1.0);
              for (std::size_t i = 0; i < scene_.lights.size(); ++i) {
                const Light& l = scene_.lights[i];
                if (l.shadow == Light::Shadow::None) continue;
                Vec3d L;
                double dist;
                light_direction(l, sp.p, &L, &dist);
                if (!(n.dot(L) > 0)) continue;
                ++st.shadow_rays;
                const Vec3d o = sp.p + (ref::kShadowOffsetEpsilons * rs.hit_epsilon) * n;
                if (occluded(o, L, std::min(dist, rs.max_distance))) shadow[i] = 0.0;
              }
              c = shade(sp, scene_, shadow);
            }
          }
          if (color)
            for (int k = 0; k < 3; ++k) color->at(I, J, k) = static_cast<float>(c[k]);
          if (depth) depth->at(I, J) = static_cast<float>(t);
        }
      });
    });
    for (const RenderStats& r : rows) out.stats.merge(r);
  };
  if (!opts.depth_only) out.normal = Image(W, H, 3, 0.0f);
  Image* normal = opts.depth_only ? nullptr : &out.normal;
  pass(s, !opts.depth_only, &big, s == 1 ? &out.depth : nullptr, s == 1 ? normal : nullptr);
  out.color = downsample(big, s);
  if (s > 1) pass(1, false, nullptr, &out.depth, normal);
  out.stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

}  // namespace

std::unique_ptr<Renderer> make_renderer(const Scene& scene, double relative_error, bool spheres_as_meshes,
                                        std::string* why) {
  for (const Light& l : scene.lights)
    if (l.shadow == Light::Shadow::Soft) {
      *why = "soft shadows are a sphere-tracing estimate: Embree has no equivalent";
      return nullptr;
    }
  if (scene.render.ambient_occlusion) {
    *why = "ambient occlusion is a sphere-tracing estimate: Embree has no equivalent";
    return nullptr;
  }
  std::vector<SceneObjectMesh> objects;
  if (scene.sdf) {
    auto o = tessellate_world(*scene.sdf, relative_error, spheres_as_meshes, scene.camera.eye,
                              2 * scene.render.max_distance, why, vdb::level_set_mesher());
    if (!o) return nullptr;
    objects = std::move(*o);
  }
  return std::make_unique<EmbreeRenderer>(scene, std::move(objects));
}

namespace {

class EmbreeRenderBackend final : public RenderBackend {
 public:
  explicit EmbreeRenderBackend(bool spheres_as_meshes) : meshes_(spheres_as_meshes) {}
  std::string name() const override { return meshes_ ? "embree-mesh" : "embree"; }
  BackendRole role() const override { return BackendRole::Oracle; }
  std::string description() const override {
    return version() + (meshes_ ? ": every primitive tessellated (spheres too), ROBUST scene, 1e-3 relative sagitta"
                                : ": analytic spheres, tessellated primitives (1e-3 relative sagitta), ROBUST scene");
  }
  std::unique_ptr<Renderer> prepare(const Scene& scene, std::string* why) const override {
    return make_renderer(scene, kRelativeError, meshes_, why);
  }

 private:
  bool meshes_;
};

}  // namespace

void register_render_backends(Registry& r) {
  r.add(std::make_unique<EmbreeRenderBackend>(false));
  r.add(std::make_unique<EmbreeRenderBackend>(true));
}

}  // namespace softmarch::embree
