// @brief Light space, the twin of reference/light_space.h: light distances, map coordinates,
// the map's texel rays and the light path from a point. The frame comes from the Frame block
// (ls* members), filled from the reference's LightSpace.

bool lsDirectional() { return lsFlags.x != 0; }

// World distance from the light (directional: from the near plane) to `pWorld`.
float lightDistance(vec3 pWorld) {
  if (lsDirectional()) return dot3(pWorld - lsCentreWorld.xyz, lsForwardWorld.xyz) + lsParams.x;
  return length3(pWorld - lsPositionWorld.xyz);
}

// Continuous map coordinates of `pWorld`, texel centres at i + 0.5, for a map of `res`.
vec2 mapFromWorld(vec3 pWorld, ivec2 res) {
  vec3 q = pWorld - (lsDirectional() ? lsCentreWorld.xyz : lsPositionWorld.xyz);
  vec2 ndc = lsDirectional()
                 ? vec2(dot3(q, lsRightWorld.xyz), dot3(q, lsUpWorld.xyz)) / lsParams.x
                 : vec2(dot3(q, lsRightWorld.xyz), dot3(q, lsUpWorld.xyz)) /
                       (dot3(q, lsForwardWorld.xyz) * lsParams.y);
  precise vec2 xy = (ndc * 0.5 + 0.5) * vec2(float(res.x), float(res.y));
  return xy;
}

// The ray through the centre of map texel (i, j); its parameter is the light distance.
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
    o = lsPositionWorld.xyz;
    d = lsForwardWorld.xyz + sx * tanHalfAngle * lsRightWorld.xyz + sy * tanHalfAngle * lsUpWorld.xyz;
    d = normalize3(d);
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
    vec3 d = lsPositionWorld.xyz - pWorld;
    limit = length3(d);
    dirWorld = d / limit;
  }
  float tNear, tFar;
  startWorld = 0.0;
  lengthWorld = 0.0;
  if (intersectBox(pWorld, dirWorld, boxMinWorld.xyz, boxMaxWorld.xyz, tNear, tFar)) {
    lengthWorld = min(max(tFar, 0.0), limit);
    startWorld = min(max(tNear, 0.0), lengthWorld);
  }
}
