// CollisionAvoidanceLimit: for each pair (a, b) of signed distance d < d_detect (mj_geomDistance,
// closest points p_a, p_b, unit normal n from a to b), with Δ = J_b(p_b) − J_a(p_a) and
// Ω = ρ (J^ω_b − J^ω_a) (ρ the sum of the bounding radii):
//   −nᵀ Δ dq ≤ max(g (d − d_min), −s),   ±Δ dq ≤ s,   ±Ω dq ≤ s   (13 rows).
#include <cmath>

#include "core.h"

namespace qpik {
namespace {

constexpr int kRows = 13;  // a pair's rows: the distance, then ± the six relative motions

class CollisionAvoidanceLimit final : public LimitKernel {
 public:
  CollisionAvoidanceLimit(int nv, std::vector<GeomPair> pairs, double minimum_distance,
                          double detection_distance, double gain, double max_step)
      : pairs_(std::move(pairs)),
        minimum_distance_(minimum_distance),
        detection_distance_(detection_distance),
        gain_(gain),
        max_step_(max_step),
        jacobians_(4 * 3 * nv) {}

  int inequalities() const override { return kRows * static_cast<int>(pairs_.size()); }

  int inequality(const State& state, double* matrix, double* vector, int* labels) override {
    const mjModel* m = state.model;
    mjData* d = state.data;
    const int nv = m->nv;
    int rows = 0;
    for (int pair = 0; pair < static_cast<int>(pairs_.size()); ++pair) {
      const GeomPair& p = pairs_[pair];
      double centres[3];
      mju_sub3(centres, d->geom_xpos + 3 * p.geom_a, d->geom_xpos + 3 * p.geom_b);
      if (p.bounded && mju_norm3(centres) - p.radii >= detection_distance_) continue;
      double fromto[6];
      const double distance =
          mj_geomDistance(m, d, p.geom_a, p.geom_b, detection_distance_, fromto);
      if (distance >= detection_distance_) continue;
      double normal[3];
      unit_normal(d, p, distance, fromto, normal);
      double* linear_a = jacobians_.data();
      double* linear_b = linear_a + 3 * nv;
      double* angular_a = linear_b + 3 * nv;
      double* angular_b = angular_a + 3 * nv;
      mj_jac(m, d, linear_a, angular_a, fromto, p.body_a);
      mj_jac(m, d, linear_b, angular_b, fromto + 3, p.body_b);
      double* distance_row = matrix + rows * nv;
      double* relative = distance_row + nv;  // Δ then Ω
      for (int i = 0; i < 3 * nv; ++i) {
        relative[i] = linear_b[i] - linear_a[i];
        relative[3 * nv + i] = (angular_b[i] - angular_a[i]) * p.radii;
      }
      for (int j = 0; j < nv; ++j) {
        distance_row[j] = -(normal[0] * relative[j] + normal[1] * relative[nv + j] +
                            normal[2] * relative[2 * nv + j]);
      }
      for (int i = 0; i < 6 * nv; ++i) relative[6 * nv + i] = -relative[i];
      vector[rows] = std::fmax(gain_ * (distance - minimum_distance_), -max_step_);
      for (int r = 1; r < kRows; ++r) vector[rows + r] = max_step_;
      for (int r = 0; r < kRows; ++r) labels[rows + r] = kRows * pair + r;
      rows += kRows;
    }
    return rows;
  }

 private:
  // n from a to b at the closest points, or between the centres where the points coincide.
  static void unit_normal(const mjData* d, const GeomPair& p, double distance,
                          const double* fromto, double* normal) {
    mju_sub3(normal, fromto + 3, fromto);
    double length = mju_norm3(normal);
    if (length > 1e-12) {
      for (int k = 0; k < 3; ++k) normal[k] = (distance >= 0.0 ? 1.0 : -1.0) * normal[k] / length;
      return;
    }
    mju_sub3(normal, d->geom_xpos + 3 * p.geom_b, d->geom_xpos + 3 * p.geom_a);
    length = mju_norm3(normal);
    if (length > 1e-12) {
      for (int k = 0; k < 3; ++k) normal[k] /= length;
    } else {
      normal[0] = 0.0, normal[1] = 0.0, normal[2] = 1.0;
    }
  }

  std::vector<GeomPair> pairs_;
  double minimum_distance_, detection_distance_, gain_, max_step_;
  std::vector<double> jacobians_;  // J_p and J_ω at both closest points, 3 x nv each
};

}  // namespace

std::unique_ptr<LimitKernel> collision_avoidance_limit(int nv, std::vector<GeomPair> pairs,
                                                       double minimum_distance,
                                                       double detection_distance, double gain,
                                                       double max_step) {
  return std::make_unique<CollisionAvoidanceLimit>(nv, std::move(pairs), minimum_distance,
                                                   detection_distance, gain, max_step);
}

}  // namespace qpik
