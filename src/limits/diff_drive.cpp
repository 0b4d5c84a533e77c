// DiffDriveBase: no slip −sin θ dx + cos θ dy = 0; wheels ±(cos θ dx + sin θ dy ± b/2 dθ) ≤ r φ̇ dt.
#include <cmath>

#include "core.h"

namespace qpik {
namespace {

class DiffDriveBase final : public LimitKernel {
 public:
  DiffDriveBase(int nv, const int* dofs, int yaw_qpos, double wheel_radius, double track_width,
                double max_wheel_speed)
      : nv_(nv),
        yaw_qpos_(yaw_qpos),
        wheel_radius_(wheel_radius),
        track_width_(track_width),
        max_wheel_speed_(max_wheel_speed) {
    for (int i = 0; i < 3; ++i) dofs_[i] = dofs[i];
  }

  int equalities() const override { return 1; }
  int inequalities() const override { return max_wheel_speed_ < 0.0 ? 0 : 4; }

  void equality(const State& state, double* matrix, double* vector) override {
    const double theta = state.data->qpos[yaw_qpos_];
    mju_zero(matrix, nv_);
    matrix[dofs_[0]] = -std::sin(theta);
    matrix[dofs_[1]] = std::cos(theta);
    vector[0] = 0.0;
  }

  int inequality(const State& state, double* matrix, double* vector, int* labels) override {
    const double theta = state.data->qpos[yaw_qpos_];
    const double cos = std::cos(theta), sin = std::sin(theta);
    mju_zero(matrix, 4 * nv_);
    for (int row = 0; row < 4; ++row) {
      const double sign = row < 2 ? 1.0 : -1.0;
      const double side = row % 2 == 0 ? -1.0 : 1.0;
      double* line = matrix + row * nv_;
      line[dofs_[0]] = sign * cos;
      line[dofs_[1]] = sign * sin;
      line[dofs_[2]] = sign * (side * track_width_ / 2.0);
      vector[row] = wheel_radius_ * max_wheel_speed_ * state.dt;
      labels[row] = row;
    }
    return 4;
  }

 private:
  int nv_, dofs_[3], yaw_qpos_;
  double wheel_radius_, track_width_, max_wheel_speed_;
};

// max_wheel_speed < 0: no wheel-speed rows (the radius and track width then unused).
std::unique_ptr<LimitKernel> make(const Parameters& p, const mjModel* m) {
  const std::vector<int> dofs = p.ints("dofs", 3);
  return std::make_unique<DiffDriveBase>(m->nv, dofs.data(), p.integer("yaw_qpos"),
                                         p.number("wheel_radius"), p.number("track_width"),
                                         p.number("max_wheel_speed"));
}

QPIK_LIMIT_KERNEL("diff_drive", make);

}  // namespace
}  // namespace qpik
