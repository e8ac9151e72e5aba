#include "oracles/embree/embree.h"

#include <embree3/rtcore.h>

#include <stdexcept>

namespace softmarch::embree {

std::string version() { return "Embree " RTC_VERSION_STRING; }

std::vector<double> sphere_hits(std::span<const Vec4d> spheres, std::span<const Ray> rays) {
  RTCDevice device = rtcNewDevice("threads=1");
  if (!device) throw std::runtime_error("Embree: rtcNewDevice failed");
  RTCScene scene = rtcNewScene(device);
  rtcSetSceneFlags(scene, RTC_SCENE_FLAG_ROBUST);
  RTCGeometry geom = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_SPHERE_POINT);
  auto* buf = static_cast<float*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT4,
                                                          4 * sizeof(float), spheres.size()));
  for (std::size_t i = 0; i < spheres.size(); ++i)
    for (int k = 0; k < 4; ++k) buf[4 * i + k] = static_cast<float>(spheres[i][k]);
  rtcCommitGeometry(geom);
  rtcAttachGeometry(scene, geom);
  rtcReleaseGeometry(geom);
  rtcCommitScene(scene);

  std::vector<double> t(rays.size(), kInf);
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  for (std::size_t i = 0; i < rays.size(); ++i) {
    RTCRayHit rh{};
    rh.ray.org_x = static_cast<float>(rays[i].origin.x());
    rh.ray.org_y = static_cast<float>(rays[i].origin.y());
    rh.ray.org_z = static_cast<float>(rays[i].origin.z());
    rh.ray.dir_x = static_cast<float>(rays[i].direction.x());
    rh.ray.dir_y = static_cast<float>(rays[i].direction.y());
    rh.ray.dir_z = static_cast<float>(rays[i].direction.z());
    rh.ray.tnear = 0.0f;
    rh.ray.tfar = std::numeric_limits<float>::infinity();
    rh.ray.mask = 0xFFFFFFFFu;
    rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rtcIntersect1(scene, &ctx, &rh);
    if (rh.hit.geomID != RTC_INVALID_GEOMETRY_ID) t[i] = rh.ray.tfar;
  }
  rtcReleaseScene(scene);
  rtcReleaseDevice(device);
  return t;
}

}  // namespace softmarch::embree
