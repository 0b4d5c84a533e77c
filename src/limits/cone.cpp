// ConeLimit: with a = R a_local, θ = atan2(‖a × d‖, a·d), u = (a × d) / ‖a × d‖:
//   −uᵀ J_ω dq ≤ max(g (θ_max − θ), −s)   (the row 0 where a × d = 0).
#include <cmath>

#include "core.h"

namespace qpik {
namespace {

class ConeLimit final : public LimitKernel {
 public:
  ConeLimit(int nv, int kind, int id, const std::vector<double>& axis,
            const std::vector<double>& direction, double max_angle, double gain, double max_step)
      : frame_{kind, id}, linear_(3 * nv), angular_(3 * nv), max_angle_(max_angle), gain_(gain),
        max_step_(max_step) {
    mju_copy3(axis_, axis.data());
    mju_copy3(direction_, direction.data());
  }

  int inequalities() const override { return 1; }

  int inequality(const State& state, double* matrix, double* vector, int* labels) override {
    const int nv = state.model->nv;
    const double* position;
    const double* rotation;
    frame_.pose(state.data, &position, &rotation);
    double axis[3], cross[3];
    mju_mulMatVec3(axis, rotation, axis_);
    mju_cross(cross, axis, direction_);
    const double length = std::sqrt(mju_dot3(cross, cross));
    frame_.jacobian(state, linear_.data(), angular_.data());
    if (length > 0.0) {
      const double u[3] = {cross[0] / length, cross[1] / length, cross[2] / length};
      for (int j = 0; j < nv; ++j) {
        matrix[j] = -(u[0] * angular_[j] + u[1] * angular_[nv + j] + u[2] * angular_[2 * nv + j]);
      }
    } else {
      mju_zero(matrix, nv);
    }
    const double gap = max_angle_ - std::atan2(length, mju_dot3(axis, direction_));
    vector[0] = std::fmax(gain_ * gap, -max_step_);
    labels[0] = 0;
    return 1;
  }

 private:
  Frame frame_;
  std::vector<double> linear_, angular_;
  double axis_[3], direction_[3];
  double max_angle_, gain_, max_step_;
};

std::unique_ptr<LimitKernel> make(const Parameters& p, const mjModel* m) {
  return std::make_unique<ConeLimit>(m->nv, p.integer("kind"), p.integer("id"),
                                     p.doubles("axis", 3), p.doubles("direction", 3),
                                     p.number("max_angle"), p.number("gain"),
                                     p.number("max_step"));
}

QPIK_LIMIT_KERNEL("cone", make);

}  // namespace
}  // namespace qpik
