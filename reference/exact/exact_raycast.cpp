// The exact raycast (exact_raycast.h): one primary ray's continuous emission-absorption
// integral, as the class ExactRay with one method per step of the quadrature.
#include "exact/exact_raycast.h"

#include <algorithm>
#include <cmath>
#include <queue>
#include <utility>
#include <vector>

#include "exact/exact_walk.h"

namespace vs {
namespace {

using glm::dvec3;
using glm::dvec4;
using R = GaussKronrod7;

// A step's optical depth at most this: exp(-tau) over the step stays within what the degree-6
// interpolant integrates to the requested error without wasted bisections.
constexpr double kMaxStepDepth = 2.0;
// Shares of the requested error: quadrature, early stop, shadow factors (for a 0/1 shadow, the
// unresolved steps).
constexpr double kRayQuadratureShare = 0.5, kRayTruncationShare = 0.25, kRayShadowShare = 0.25;
constexpr int kMaxRayDepth = 40;

// Q[i][j] = integral from -1 to node i of the Lagrange basis polynomial of node j, for K7's
// nodes (all 7) and G3's (nodes 1, 3, 5); computed once.
struct SpectralIntegration {
  double k7[7][7];
  double g3[3][3];
};

// Q[i][j] = integral from -1 to x_i of the Lagrange polynomial l_j of the nodes x (n of them):
// l_j's monomial coefficients by multiplying out its factors, then integrated term by term.
template <int n>
void lagrangeIntegrals(const double* x, double (&q)[n][n]) {
  for (int j = 0; j < n; ++j) {
    std::vector<double> c(1, 1.0);  // coefficients of l_j, lowest power first
    for (int m = 0; m < n; ++m) {
      if (m == j) continue;
      const double scale = 1.0 / (x[j] - x[m]);
      std::vector<double> next(c.size() + 1, 0.0);
      for (size_t k = 0; k < c.size(); ++k) {
        next[k + 1] += c[k] * scale;
        next[k] -= c[k] * x[m] * scale;
      }
      c.swap(next);
    }
    for (int i = 0; i < n; ++i) {
      double sum = 0, xi = 1, lo = 1;  // x_i^(k+1) and (-1)^(k+1), built up as k grows
      for (size_t k = 0; k < c.size(); ++k) {
        xi *= x[i];
        lo *= -1;
        sum += c[k] * (xi - lo) / double(k + 1);
      }
      q[i][j] = sum;
    }
  }
}

const SpectralIntegration& spectralIntegration() {
  static const SpectralIntegration q = [] {
    SpectralIntegration r;
    lagrangeIntegrals<7>(GaussKronrod7::node, r.k7);
    const double g3[3] = {GaussKronrod7::node[1], GaussKronrod7::node[3], GaussKronrod7::node[5]};
    lagrangeIntegrals<3>(g3, r.g3);
    return r;
  }();
  return q;
}

// The Henyey-Greenstein phase function in double (common.h's, for exact mode).
double phaseHenyeyGreensteinExact(double g, double cosTheta) {
  const double base = 1 + g * g - 2 * g * cosTheta;
  return (1 - g * g) / (4 * kPiExact * base * std::sqrt(base));
}

double maxAbs(dvec3 v) { return std::max({std::abs(v.x), std::abs(v.y), std::abs(v.z)}); }

// One step [v0, v1] of a smooth run, in its map's variable v in [0, 1].
struct RunStep {
  CellRun run;
  RunMap map;
  double v0 = 0, v1 = 1;
  double mid() const { return 0.5 * (v0 + v1); }
};

// One quadrature step at the 7 Kronrod nodes: optical depth (K7, and |K7 - G3|) and each node's
// colour weight T(node) sigma dt, relative to the step's entry, by spectral integration (wG on
// G3's nodes, 0 elsewhere).
struct StepNodes {
  double t[7], g[7], wK[7], wG[7];
  dvec4 rgba[7];
  double tauK = 0, tauErr = 0;
};

// A shaded sample split by the shadow factor: colour = ambient + S lit (lit >= 0: the table's
// colours and the light's are validated non-negative).
struct ShadeParts {
  dvec3 ambient{0}, lit{0};
};

// A step's |K7 - G3| of the ambient part (smooth on a run) and of the unshadowed lit part
// (Phong's clamp of n.L and its gradient threshold put kinks and jumps in it).
struct PartErrors {
  double ambient = 0, lit = 0;
};

// A 0/1-shadow step's K7 sums: ambient, unshadowed lit and lit times each node's S.
struct ShadowSums {
  dvec3 ambient{0}, lit{0}, litShadowed{0};
};

// An unresolved step of a 0/1 shadow, with what it put into the colour and the error.
struct Pending {
  double bound;  // |true - estimate| of its lit part
  RunStep step;
  double T0;
  dvec3 contribution;
  double settledError;  // its error outside the bound (quadrature of the smooth parts)
  bool operator<(const Pending& b) const { return bound < b.bound; }
};

// A step's far end and the 0/1 shadow found there: the next step starts at it.
struct StepEnd {
  double t = -INFINITY, S = 0;
};

// One primary ray's integral (castRayExact): the walk over smooth runs, the quadrature of each
// step with its bisections, the 0/1 shadow's unresolved steps and their refinement.
class ExactRay {
 public:
  ExactRay(const RaycastSetup& s, const ExactRaycastSetup& e, vec3 originWorld, vec3 dirWorld,
           ExactShadowFn shadow, const RayStop& stop);
  ExactPixel cast(ExactCounters* counters);

 private:
  bool enterBox();
  bool integrateRun(const CellRun& run, double a, double b);
  void compositeSurface(double t, dvec4 rgba);
  bool stepOver(const RunStep& st, int depth);
  bool bisect(const RunStep& st, int depth);
  bool acceptWithStepShadow(const RunStep& st, double T0, bool canSplit, const StepNodes& n);
  bool acceptWithSmoothShadow(const RunStep& st, double T0, bool canSplit, const StepNodes& n);
  bool advancePast(const StepNodes& n);
  void sampleStep(const RunStep& st, StepNodes& n);
  void weighStep(const RunStep& st, StepNodes& n) const;
  void shadowStep(const RunStep& st, double T0, const StepNodes& n, const ShadeParts (&sh)[7],
                  PartErrors pe);
  bool nodeShadows(const RunStep& st, const StepNodes& n, double (&S)[7]);
  double unresolvedBound(const ShadowSums& sums, double T0, bool litResolved, const StepNodes& n,
                         PartErrors pe) const;
  void refineUnresolved();
  void splitPending(const Pending& top);
  void settleUnresolved();
  ExactPixel finish();
  PartErrors shadeParts(const StepNodes& n, ShadeParts (&sh)[7]) const;
  ShadeParts shadeAt(double t, dvec4 rgba) const;
  ShadeParts scatterAt(const dvec3& albedo, const dvec3& pWorld) const;
  ShadeParts phongAt(const dvec3& albedo, const dvec3& u, const dvec3& pWorld) const;
  dvec3 gradientAt(const dvec3& u) const;
  dvec3 toLightRawAt(const dvec3& pWorld) const;
  Estimate shadowAt(double t) const;
  double allowedOver(const RunStep& st) const;

  // The frame and the ray.
  const RaycastSetup& s_;
  const ExactRaycastSetup& e_;
  const PhongParams& p_;
  const ExactShadowFn shadow_;
  const dvec4 behind_;
  const double tStopWorld_;
  const dvec3 o_, d_;
  const ColourBounds bounds_;
  const double dColourdS_;
  // At least 1: the opacity channel's error is T times the optical depth's.
  const double cMax_;
  const double shadowError_;
  const bool stepShadow_;
  // Inside the box (enterBox): the ray in texel coordinates, its interval and the quadrature's
  // error budget per world unit.
  dvec3 uO_{0}, uD_{0};
  double tStart_ = 0, tEnd_ = 0, budgetPerWorld_ = 0;
  // The integral so far.
  double tau_ = 0, error_ = 0;
  dvec3 C_{0};
  int steps_ = 0;
  ExactCounters local_;
  std::priority_queue<Pending> pending_;
  double unresolved_ = 0;  // the pending bounds' running sum: the refinement's stopping test
  StepEnd lastEnd_;
  ExactPixel px_;
};

ExactRay::ExactRay(const RaycastSetup& s, const ExactRaycastSetup& e, vec3 originWorld,
                   vec3 dirWorld, ExactShadowFn shadow, const RayStop& stop)
    : s_(s),
      e_(e),
      p_(s.phong),
      shadow_(shadow),
      behind_(stop.behind ? *stop.behind : s.background),
      tStopWorld_(double(stop.tStopWorld)),
      o_(originWorld),
      d_(dirWorld),
      bounds_(colourBounds(s)),
      dColourdS_(bounds_.perShadow),
      cMax_(std::max({1.0, bounds_.colour, std::abs(behind_.r), std::abs(behind_.g),
                      std::abs(behind_.b), std::abs(behind_.a)})),
      shadowError_(dColourdS_ > 0 ? kRayShadowShare * e.error / dColourdS_ : e.error),
      stepShadow_(e.stepShadow && shadowScalesColour(p_)) {}

ExactPixel ExactRay::cast(ExactCounters* counters) {
  if (enterBox()) {
    walkCells(s_, uO_, uD_, tStart_, tEnd_, true, [&](const CellRun& run) {
      return forEachSmoothRun(run, e_.kinks->rgba,
                              [&](double a, double b) { return integrateRun(run, a, b); });
    });
    refineUnresolved();
    settleUnresolved();
    if (counters) {
      counters->runs += local_.runs;
      counters->evaluations += local_.evaluations;
    }
  }
  return finish();
}

// The ray in texel coordinates and its interval in the box; false when it misses the box.
bool ExactRay::enterBox() {
  double tNear, tFar;
  if (!boxIntervalExact(s_, o_, d_, tNear, tFar)) return false;
  const dvec3 dims(s_.volume.dims), boxMin(s_.boxMinWorld), boxMax(s_.boxMaxWorld);
  uO_ = (o_ - boxMin) / (boxMax - boxMin) * dims - 0.5;
  uD_ = d_ / (boxMax - boxMin) * dims;
  tStart_ = std::max(tNear, 0.0);
  tEnd_ = std::min(tFar, tStopWorld_);
  budgetPerWorld_ = tEnd_ > tStart_ ? kRayQuadratureShare * e_.error / (tEnd_ - tStart_) : 0.0;
  return true;
}

// The smooth run [a, b] of a cell run: skipped where alpha is 0 over it, a surface where alpha
// is 1, else integrated from its first step; false ends the ray.
bool ExactRay::integrateRun(const CellRun& run, double a, double b) {
  ++local_.runs;
  const dvec4 ca = transferAt(s_.transfer, run.field(a));
  const double aA = std::clamp(ca.a, 0.0, 1.0);
  const double aB = alphaAt(s_.transfer, run.field(b));
  const double aMid = alphaAt(s_.transfer, run.field(0.5 * (a + b)));
  local_.evaluations += 3;
  if (aA <= 0 && aB <= 0 && aMid <= 0) return true;  // alpha is 0 over the whole run
  if (px_.result.depth < 0) px_.result.depth = Real(a);
  if (aMid >= 1) {
    compositeSurface(a, ca);
    return false;
  }
  return stepOver({run, runMap(a, b, aA, aB), 0.0, 1.0}, 0);
}

// Infinite extinction: a surface at ray parameter t takes all the transmittance that is left.
void ExactRay::compositeSurface(double t, dvec4 rgba) {
  const ShadeParts sh = shadeAt(t, rgba);
  const Estimate S = shadowAt(t);
  const double T0 = std::exp(-tau_);
  C_ += T0 * (sh.ambient + S.value * sh.lit);
  error_ += T0 * S.error * dColourdS_;
  tau_ = INFINITY;
  ++steps_;
}

// One step of a smooth run, bisected until it meets its budget; false ends the ray.
bool ExactRay::stepOver(const RunStep& st, int depth) {
  StepNodes n;
  sampleStep(st, n);
  const double T0 = std::exp(-tau_);
  const bool canSplit = depth < kMaxRayDepth;
  // Stage 1: the optical depth alone (cheap: no shading) decides most bisections.
  if (canSplit && (n.tauK > kMaxStepDepth || T0 * n.tauErr * cMax_ > 0.5 * allowedOver(st)))
    return bisect(st, depth);
  // Stage 2: colours, with the optical depth to each node by spectral integration.
  weighStep(st, n);
  const bool accepted = stepShadow_ ? acceptWithStepShadow(st, T0, canSplit, n)
                                    : acceptWithSmoothShadow(st, T0, canSplit, n);
  if (!accepted) return bisect(st, depth);
  return advancePast(n);
}

bool ExactRay::bisect(const RunStep& st, int depth) {
  const double m = st.mid();
  if (!stepOver({st.run, st.map, st.v0, m}, depth + 1)) return false;
  return stepOver({st.run, st.map, m, st.v1}, depth + 1);
}

// Stage 2 with a 0/1 shadow: the ambient part decides the bisection, the lit part is settled or
// queued (shadowStep); false asks for a bisection.
bool ExactRay::acceptWithStepShadow(const RunStep& st, double T0, bool canSplit,
                                    const StepNodes& n) {
  ShadeParts sh[7];
  const PartErrors pe = shadeParts(n, sh);
  if (canSplit && T0 * pe.ambient > 0.5 * allowedOver(st)) return false;
  shadowStep(st, T0, n, sh, pe);
  return true;
}

// Stage 2 with a smooth shadow: the shaded colour with each node's S and the share of S's own
// error; false asks for a bisection.
bool ExactRay::acceptWithSmoothShadow(const RunStep& st, double T0, bool canSplit,
                                      const StepNodes& n) {
  dvec3 CK(0), CG(0);
  double shadowErr = 0;
  for (int i = 0; i < 7; ++i) {
    if (n.g[i] <= 0) continue;
    const ShadeParts sh = shadeAt(n.t[i], n.rgba[i]);
    const Estimate S = shadowAt(n.t[i]);
    const dvec3 c = sh.ambient + S.value * sh.lit;
    CK += n.wK[i] * c;
    CG += n.wG[i] * c;
    shadowErr += n.wK[i] * S.error * dColourdS_;
  }
  const double CErr = maxAbs(CK - CG);
  if (canSplit && T0 * CErr > 0.5 * allowedOver(st)) return false;
  C_ += T0 * CK;
  error_ += T0 * (CErr + n.tauErr * cMax_ + shadowErr);
  return true;
}

// The optical depth past an accepted step; false at the early stop, where nothing behind can
// change the pixel by more than T c_max.
bool ExactRay::advancePast(const StepNodes& n) {
  tau_ += n.tauK;
  ++steps_;
  if (std::exp(-tau_) * cMax_ < kRayTruncationShare * e_.error) {
    error_ += std::exp(-tau_) * cMax_;
    return false;
  }
  return true;
}

// The step's nodes: transfer colour, extinction times dt/dv, and its optical depth (K7 and
// |K7 - G3|).
void ExactRay::sampleStep(const RunStep& st, StepNodes& n) {
  const double h = 0.5 * (st.v1 - st.v0), m = st.mid();
  for (int i = 0; i < 7; ++i) {
    const double v = m + h * R::node[i];
    n.t[i] = st.map.t(v);
    n.rgba[i] = transferAt(s_.transfer, st.run.field(n.t[i]));
    n.g[i] = extinction(std::clamp(n.rgba[i].a, 0.0, 1.0), e_.referenceStepWorld) * st.map.dtdv(v);
  }
  local_.evaluations += 7;
  double tauK = 0, tauG = 0;
  for (int i = 0; i < 7; ++i) tauK += R::kronrod[i] * n.g[i], tauG += R::gauss[i] * n.g[i];
  n.tauK = h * tauK;
  n.tauErr = std::abs(h * tauK - h * tauG);
}

// The colour weights, once a step is accepted on its optical depth.
void ExactRay::weighStep(const RunStep& st, StepNodes& n) const {
  const SpectralIntegration& Q = spectralIntegration();
  const double h = 0.5 * (st.v1 - st.v0);
  for (int i = 0; i < 7; ++i) {
    n.wK[i] = n.wG[i] = 0;
    if (n.g[i] <= 0) continue;
    double tauI = 0;
    for (int j = 0; j < 7; ++j) tauI += Q.k7[i][j] * n.g[j];
    n.wK[i] = R::kronrod[i] * h * std::exp(-h * tauI) * n.g[i];
    if (R::gauss[i] > 0) {
      const int gi = i / 2;  // G3 node index: nodes 1, 3, 5
      double tauG3 = 0;
      for (int j = 0; j < 3; ++j) tauG3 += Q.g3[gi][j] * n.g[2 * j + 1];
      n.wG[i] = R::gauss[i] * h * std::exp(-h * tauG3) * n.g[i];
    }
  }
}

// A 0/1-shadow step accepted on its optical depth and ambient part, entered with transmittance
// T0. Its lit part is settled when S agrees at its ends and nodes and the quadrature meets the
// step's budget; else it is queued with a bound that needs neither (unresolvedBound).
void ExactRay::shadowStep(const RunStep& st, double T0, const StepNodes& n,
                          const ShadeParts (&sh)[7], PartErrors pe) {
  double S[7] = {};
  const bool agree = nodeShadows(st, n, S);
  ShadowSums sums;
  for (int i = 0; i < 7; ++i) {
    if (n.g[i] <= 0) continue;
    sums.ambient += n.wK[i] * sh[i].ambient;
    sums.lit += n.wK[i] * sh[i].lit;
    sums.litShadowed += n.wK[i] * S[i] * sh[i].lit;
  }
  const bool litResolved = T0 * pe.lit <= 0.5 * allowedOver(st);
  const dvec3 contribution = T0 * (sums.ambient + sums.litShadowed);
  const double settledError =
      T0 * (pe.ambient + n.tauErr * cMax_ + (agree && litResolved ? pe.lit : 0.0));
  C_ += contribution;
  error_ += settledError;
  if (agree && litResolved) return;
  const double b = unresolvedBound(sums, T0, litResolved, n, pe);
  pending_.push({b, st, T0, contribution, settledError});
  unresolved_ += b;
}

// S at the step's nodes (into S) and at its ends: a jump between two steps is inside neither's
// nodes. The end a step shares with the one before is found once. True when all agree.
bool ExactRay::nodeShadows(const RunStep& st, const StepNodes& n, double (&S)[7]) {
  const double tA = st.map.t(st.v0), tB = st.map.t(st.v1);
  const double sA = tA == lastEnd_.t ? lastEnd_.S : shadowAt(tA).value;
  const double sB = shadowAt(tB).value;
  lastEnd_ = {tB, sB};
  bool agree = sA == sB;
  for (int i = 0; i < 7; ++i) {
    if (n.g[i] <= 0) continue;
    S[i] = shadowAt(n.t[i]).value;
    agree = agree && S[i] == sA;
  }
  return agree;
}

// The bound on an unresolved step's lit part, E its node estimate:
//  - S differs, lit smooth: the true lit part lies in [0, L], L the unshadowed lit integral
//    (K7, within |K7 - G3|), and so does E: max(E, L - E) + |K7 - G3|;
//  - lit not resolved: the lit integrand lies in [0, dc/dS] and its weight, the step's
//    opacity T0 (1 - e^{-tau}), is known to tau's error: max(E, Lmax - E).
double ExactRay::unresolvedBound(const ShadowSums& sums, double T0, bool litResolved,
                                 const StepNodes& n, PartErrors pe) const {
  const dvec3 E = T0 * sums.litShadowed;
  if (litResolved) {
    const dvec3 L = T0 * sums.lit;
    return std::max(maxAbs(E), maxAbs(L - E)) + T0 * pe.lit;
  }
  const double Lmax = T0 * (-std::expm1(-n.tauK) + n.tauErr) * dColourdS_;
  return std::max(maxAbs(E), maxAbs(dvec3(Lmax) - E));
}

// Refines the unresolved steps, largest bound first, until their sum meets the shadow share of
// the error or the refinement budget is spent.
void ExactRay::refineUnresolved() {
  const double target = kRayShadowShare * e_.error;
  int splits = 0;
  while (!pending_.empty() && unresolved_ > target) {
    if (splits == e_.refinementBudget) {
      px_.budgetSpent = true;
      return;
    }
    ++splits;
    const Pending top = pending_.top();
    pending_.pop();
    splitPending(top);
  }
}

// Replaces an unresolved step's share of the colour and error by its two halves'.
void ExactRay::splitPending(const Pending& top) {
  unresolved_ -= top.bound;
  C_ -= top.contribution;
  error_ -= top.settledError;
  const double mid = top.step.mid();
  double T0 = top.T0;
  for (const auto& [v0, v1] : {std::pair{top.step.v0, mid}, std::pair{mid, top.step.v1}}) {
    const RunStep half{top.step.run, top.step.map, v0, v1};
    StepNodes n;
    sampleStep(half, n);
    weighStep(half, n);
    ShadeParts sh[7];
    shadowStep(half, T0, n, sh, shadeParts(n, sh));
    T0 *= std::exp(-n.tauK);
  }
}

// The bound left, summed afresh (the running sum is only the stopping test).
void ExactRay::settleUnresolved() {
  px_.unresolved = 0;
  for (; !pending_.empty(); pending_.pop()) px_.unresolved += pending_.top().bound;
  error_ += px_.unresolved;
}

// The pixel: the integral so far composited over what lies behind, with its error.
ExactPixel ExactRay::finish() {
  PixelResult& out = px_.result;
  out.samples = Real(steps_);
  // -expm1, not 1 - exp: an optical depth of 1e-11 keeps its digits (1 - exp(-tau) in double
  // loses about 1e-16 / tau of them, 1e-5 relative there).
  const double T = std::exp(-tau_), opacity = -std::expm1(-tau_);
  out.opacity = Real(opacity);
  out.rgba = vec4(dvec4(C_, opacity) + T * behind_);
  px_.error = error_;
  return px_;
}

// Each node's shaded parts (into sh) and the step's |K7 - G3| of each part.
PartErrors ExactRay::shadeParts(const StepNodes& n, ShadeParts (&sh)[7]) const {
  dvec3 aK(0), aG(0), lK(0), lG(0);
  for (int i = 0; i < 7; ++i) {
    if (n.g[i] <= 0) continue;
    sh[i] = shadeAt(n.t[i], n.rgba[i]);
    aK += n.wK[i] * sh[i].ambient, aG += n.wG[i] * sh[i].ambient;
    lK += n.wK[i] * sh[i].lit, lG += n.wG[i] * sh[i].lit;
  }
  return PartErrors{maxAbs(aK - aG), maxAbs(lK - lG)};
}

// The shaded colour at ray parameter t, split by the shadow factor (not evaluated here).
ShadeParts ExactRay::shadeAt(double t, dvec4 rgba) const {
  const dvec3 albedo(rgba);
  if (!shadowScalesColour(p_)) {
    ShadeParts sh;
    sh.ambient = albedo;
    return sh;
  }
  const dvec3 u = uO_ + t * uD_, pWorld = o_ + t * d_;
  if (p_.model == ShadingModel::SingleScattering) return scatterAt(albedo, pWorld);
  return phongAt(albedo, u, pWorld);
}

// Single scattering at pWorld (common.h's shadeSingleScattering in double; not shared, as
// phongAt: the kernel folds S into the phase and 1 / (4 pi) in another order).
ShadeParts ExactRay::scatterAt(const dvec3& albedo, const dvec3& pWorld) const {
  const dvec3 toLightRaw = toLightRawAt(pWorld);
  const double toLightLength = glm::length(toLightRaw);
  const double phase = toLightLength > 0
                           ? phaseHenyeyGreensteinExact(double(p_.anisotropy),
                                                        -glm::dot(toLightRaw / toLightLength, -d_))
                           : 1 / (4 * kPiExact);
  ShadeParts sh;
  sh.ambient = double(p_.ambient) * albedo;
  sh.lit = phase * albedo * dvec3(s_.light.radiance);
  return sh;
}

// Phong at texel coordinates u, world point pWorld (common.h's shadePhong in double). Not that
// kernel itself: it works in Real and applies S before the radiance, (S (diffuse + specular))
// radiance, the shaders' order, where this keeps the lit part apart from S (the 0/1 shadow's
// bounds need it) and applies S after; sharing it would move the last bits of one or the other.
ShadeParts ExactRay::phongAt(const dvec3& albedo, const dvec3& u, const dvec3& pWorld) const {
  const dvec3 g = gradientAt(u);
  // A point light on the sample: a zero direction, lit as if facing it (shadePhong's rule).
  const dvec3 toLightRaw = toLightRawAt(pWorld);
  const double toLightLength = glm::length(toLightRaw);
  const dvec3 toLight = toLightLength > 0 ? toLightRaw / toLightLength : dvec3(0);
  double len = glm::length(g), nDotL = 1, rDotV = 0;
  if (len > double(kMinGradientMagnitude) && toLightLength > 0) {
    dvec3 n = -g / len;
    nDotL = std::max(glm::dot(n, toLight), 0.0);
    dvec3 r = 2 * glm::dot(n, toLight) * n - toLight;
    rDotV = std::max(glm::dot(r, -d_), 0.0);
  }
  double highlight = p_.specular > 0 && (rDotV > 0 || p_.shininess == 0)
                         ? std::pow(rDotV, double(p_.shininess))
                         : 0.0;
  ShadeParts sh;
  sh.ambient = double(p_.ambient) * albedo;
  sh.lit = (double(p_.diffuse) * nDotL * albedo + dvec3(double(p_.specular) * highlight)) *
           dvec3(s_.light.radiance);
  return sh;
}

// The field's central-difference gradient at texel coordinates u, per world unit.
dvec3 ExactRay::gradientAt(const dvec3& u) const {
  dvec3 g;
  for (int k = 0; k < 3; ++k) {
    dvec3 h(0);
    h[k] = 1;
    g[k] = (fieldAtTexel(s_.volume, u + h) - fieldAtTexel(s_.volume, u - h)) /
           (2 * double(s_.spacingWorld[k]));
  }
  return g;
}

// Towards the light from pWorld, not normalised (zero for a point light on the sample).
dvec3 ExactRay::toLightRawAt(const dvec3& pWorld) const {
  return s_.light.directional ? dvec3(s_.light.toLightWorld)
                              : dvec3(s_.light.positionWorld) - pWorld;
}

Estimate ExactRay::shadowAt(double t) const {
  return shadowScalesColour(p_) ? Estimate(shadow_(o_ + t * d_, shadowError_)) : Estimate{1.0, 0.0};
}

// The quadrature's error budget for a step: its share of the ray's, by world length.
double ExactRay::allowedOver(const RunStep& st) const {
  return budgetPerWorld_ * (st.map.b - st.map.a) * (st.v1 - st.v0);
}

}  // namespace

ExactPixel castRayExact(const RaycastSetup& s, const ExactRaycastSetup& e, vec3 originWorld,
                        vec3 dirWorld, ExactShadowFn shadow, const RayStop& stop,
                        ExactCounters* counters) {
  return ExactRay(s, e, originWorld, dirWorld, shadow, stop).cast(counters);
}

}  // namespace vs
