// @brief The scalar type of the reference math and the GLM vector types built on it.
//
// Float by default, as the shaders are; configure with -DVOLSHADOW_DOUBLE=ON to run the same
// reference in double and so separate precision error from algorithm error. Volume storage stays
// float in both builds (it is what a GPU texture holds).
#pragma once

#include <glm/glm.hpp>

namespace vs {

#ifdef VOLSHADOW_DOUBLE
using Real = double;
#else
using Real = float;
#endif

using vec2 = glm::vec<2, Real>;
using vec3 = glm::vec<3, Real>;
using vec4 = glm::vec<4, Real>;
using mat3 = glm::mat<3, 3, Real>;
using mat4 = glm::mat<4, 4, Real>;
using ivec3 = glm::ivec3;

}  // namespace vs
