#include "mesh/mesh_scene.h"

#include <embree3/rtcore.h>

#include <cstring>
#include <limits>
#include <stdexcept>
#include <string>

namespace vs {
namespace {

std::atomic<int> gDevicesCreated{0};

void check(RTCDevice device, const char* what) {
  RTCError e = rtcGetDeviceError(device);
  if (e != RTC_ERROR_NONE)
    throw std::runtime_error(std::string("Embree: ") + what + " failed (error " +
                             std::to_string(int(e)) + ")");
}

}  // namespace

struct MeshScene::Embree {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  ~Embree() {
    if (scene) rtcReleaseScene(scene);
    if (device) rtcReleaseDevice(device);
  }
};

int meshDevicesCreated() { return gDevicesCreated.load(); }

MeshScene::MeshScene(std::vector<TriangleMesh> meshes)
    : embree_(std::make_unique<Embree>()), meshes_(std::move(meshes)) {
  // Step 1: the device.
  embree_->device = rtcNewDevice(nullptr);
  if (!embree_->device) throw std::runtime_error("Embree: cannot create a device");
  ++gDevicesCreated;
  // Step 2: one triangle geometry per mesh; geometry IDs equal mesh indices.
  embree_->scene = rtcNewScene(embree_->device);
  rtcSetSceneFlags(embree_->scene, RTC_SCENE_FLAG_ROBUST);
  rtcSetSceneBuildQuality(embree_->scene, RTC_BUILD_QUALITY_HIGH);
  boundsMin_ = vec3(std::numeric_limits<Real>::max());
  boundsMax_ = vec3(-std::numeric_limits<Real>::max());
  int triangles = 0;
  for (size_t i = 0; i < meshes_.size(); ++i) {
    const TriangleMesh& m = meshes_[i];
    firstTriangle_.push_back(triangles);
    triangles += int(m.triangles.size());
    RTCGeometry g = rtcNewGeometry(embree_->device, RTC_GEOMETRY_TYPE_TRIANGLE);
    auto* v =
        static_cast<float*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                    3 * sizeof(float), m.positionsWorld.size()));
    auto* idx = static_cast<uint32_t*>(rtcSetNewGeometryBuffer(
        g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(uint32_t), m.triangles.size()));
    check(embree_->device, "allocating mesh buffers");
    std::memcpy(v, m.positionsWorld.data(), m.positionsWorld.size() * sizeof(glm::vec3));
    std::memcpy(idx, m.triangles.data(), m.triangles.size() * sizeof(glm::uvec3));
    for (const auto& p : m.positionsWorld) {
      boundsMin_ = glm::min(boundsMin_, vec3(p));
      boundsMax_ = glm::max(boundsMax_, vec3(p));
    }
    rtcCommitGeometry(g);
    rtcAttachGeometryByID(embree_->scene, g, unsigned(i));
    rtcReleaseGeometry(g);
  }
  // Step 3: the BVH (Embree's builders give the same hierarchy for any thread count).
  rtcCommitScene(embree_->scene);
  check(embree_->device, "building the mesh BVH");
}

MeshScene::~MeshScene() = default;

size_t MeshScene::triangleCount() const {
  size_t n = 0;
  for (const auto& m : meshes_) n += m.triangles.size();
  return n;
}

bool MeshScene::intersect(vec3 o, vec3 d, Real tNear, Real tFar, MeshHit& hit) const {
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  RTCRayHit rh{};
  rh.ray.org_x = float(o.x), rh.ray.org_y = float(o.y), rh.ray.org_z = float(o.z);
  rh.ray.dir_x = float(d.x), rh.ray.dir_y = float(d.y), rh.ray.dir_z = float(d.z);
  rh.ray.tnear = float(tNear);
  rh.ray.tfar = float(tFar);
  rh.ray.mask = ~0u;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(embree_->scene, &ctx, &rh);
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return false;
  // Embree finds the triangle; its plane gives t and the normal, by the formulas the GPU twin
  // (shaders/mesh.glsl) evaluates for the triangle its rasterizer found, so both agree to the
  // last bits rather than to Embree's own rounding.
  const TriangleMesh& m = meshes_[rh.hit.geomID];
  const glm::uvec3 tri = m.triangles[rh.hit.primID];
  const vec3 v0(m.positionsWorld[tri.x]), v1(m.positionsWorld[tri.y]), v2(m.positionsWorld[tri.z]);
  vec3 n = triangleNormal(v0, v1, v2);
  hit.t = planeHit(o, d, v0, n);
  hit.normalWorld = glm::dot(n, d) > 0 ? -n : n;
  hit.mesh = int(rh.hit.geomID);
  hit.triangle = firstTriangle_[rh.hit.geomID] + int(rh.hit.primID);
  return true;
}

bool MeshScene::occluded(vec3 o, vec3 d, Real tNear, Real tFar) const {
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  RTCRay ray{};
  ray.org_x = float(o.x), ray.org_y = float(o.y), ray.org_z = float(o.z);
  ray.dir_x = float(d.x), ray.dir_y = float(d.y), ray.dir_z = float(d.z);
  ray.tnear = float(tNear);
  ray.tfar = float(tFar);
  ray.mask = ~0u;
  rtcOccluded1(embree_->scene, &ctx, &ray);
  return ray.tfar < 0;  // Embree sets tfar to -inf on a hit
}

}  // namespace vs
