// @brief Light space, the twin of reference/march/light_space.h: light distances, map coordinates,
// the map's texel rays and the light path from a point. The frame comes from the Frame block
// (ls* members), filled from the reference's LightSpace.

bool lsDirectional() { return lsFlags.x != 0; }

// lsParams: x radius, y tanHalfAngle, z the point light's distance D from the centre, w near.
float lsNearMinusDistance() { return lsParams.w > 0.0 ? -lsParams.x : -lsParams.z; }

// World distance of `pWorld` beyond the near surface (reference/march/light_space.h lightDistance):
// for a point light |p - L| - D = dot(q, q/D + 2 f) / (|q/D + f| + 1), q = p - centre.
float lightDistance(vec3 pWorld) {
  vec3 q = pWorld - lsCentreWorld.xyz;
  if (lsDirectional()) return dot3(q, lsForwardWorld.xyz) + lsParams.x;
  if (lsParams.w > 0.0) {
    vec3 qd = q / lsParams.z;
    precise vec3 twoF = qd + 2.0 * lsForwardWorld.xyz;
    precise float r = dot3(q, twoF) / (length3(qd + lsForwardWorld.xyz) + 1.0) + lsParams.x;
    return r;
  }
  return stableLength(pWorld - lsPositionWorld.xyz);
}

// Continuous map coordinates of `pWorld`, texel centres at i + 0.5, for a map of `res`.
vec2 mapFromWorld(vec3 pWorld, ivec2 res) {
  vec3 q = pWorld - lsCentreWorld.xyz;
  precise float wPoint = dot3(q, lsForwardWorld.xyz) + lsParams.z;
  vec2 ndc = lsDirectional()
                 ? vec2(dot3(q, lsRightWorld.xyz), dot3(q, lsUpWorld.xyz)) / lsParams.x
                 : vec2(dot3(q, lsRightWorld.xyz), dot3(q, lsUpWorld.xyz)) /
                       (wPoint * lsParams.y);
  precise vec2 xy = (ndc * 0.5 + 0.5) * vec2(float(res.x), float(res.y));
  return xy;
}

// The ray through the centre of map texel (i, j); its parameter is the light distance. A point
// light's starts on the near sphere: centre + (f (near - D - D (k - 1)) + w near) / k.
void texelRay(int i, int j, ivec2 res, out vec3 originWorld, out vec3 dirWorld) {
  float sx = 2.0 * (float(i) + 0.5) / float(res.x) - 1.0;
  float sy = 2.0 * (float(j) + 0.5) / float(res.y) - 1.0;
  float radius = lsParams.x, tanHalfAngle = lsParams.y;
  precise vec3 o, d;
  if (lsDirectional()) {
    o = lsCentreWorld.xyz + sx * radius * lsRightWorld.xyz + sy * radius * lsUpWorld.xyz -
                  radius * lsForwardWorld.xyz;
    d = lsForwardWorld.xyz;
  } else {
    precise vec3 w = sx * tanHalfAngle * lsRightWorld.xyz + sy * tanHalfAngle * lsUpWorld.xyz;
    float ww = dot3(w, w);
    precise float k = sqrt(1.0 + ww);
    precise float kMinusOneD = lsParams.z * (ww / (1.0 + k));
    o = lsCentreWorld.xyz +
        (lsForwardWorld.xyz * (lsNearMinusDistance() - kMinusOneD) + w * lsParams.w) / k;
    d = (lsForwardWorld.xyz + w) / k;
  }
  originWorld = o;
  dirWorld = d;
}

// Direction towards the light, and where the light path from the point runs inside the volume
// box: from `startWorld` (0 inside the box; the entry distance for a point outside it, such as
// a mesh surface) to `lengthWorld`; both 0 when it misses the box.
void lightPath(vec3 pWorld, out vec3 dirWorld, out float startWorld, out float lengthWorld) {
  float limit = kFar;
  if (lsDirectional()) {
    dirWorld = lsToLightWorld.xyz;
  } else {
    // A light on the point: zero length and direction, so the path is empty (S = 1).
    vec3 d = lsPositionWorld.xyz - pWorld;
    limit = stableLength(d);
    dirWorld = stableNormalize(d);
  }
  float tNear, tFar;
  startWorld = 0.0;
  lengthWorld = 0.0;
  if (intersectBox(pWorld, dirWorld, boxMinWorld.xyz, boxMaxWorld.xyz, tNear, tFar)) {
    lengthWorld = min(max(tFar, 0.0), limit);
    startWorld = min(max(tNear, 0.0), lengthWorld);
  }
}
