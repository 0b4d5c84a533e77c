// JointPositionLimit: min(0, g (q_min − q)) ≤ dq ≤ max(0, g (q_max − q)).
#include <cmath>

#include "core.h"

namespace qpik {
namespace {

class JointPositionLimit final : public LimitKernel {
 public:
  JointPositionLimit(std::vector<int> qpos, std::vector<int> dofs, std::vector<double> low,
                     std::vector<double> high, double gain)
      : qpos_(std::move(qpos)),
        dofs_(std::move(dofs)),
        low_(std::move(low)),
        high_(std::move(high)),
        gain_(gain) {}

  int bounded() const override { return static_cast<int>(dofs_.size()); }
  const int* dofs() const override { return dofs_.data(); }

  void bounds(const State& state, double* lower, double* upper) override {
    const double* q = state.data->qpos;
    for (int i = 0; i < bounded(); ++i) {
      double below = low_[i] - q[qpos_[i]], above = high_[i] - q[qpos_[i]];
      if (gain_ != 1.0) below *= gain_, above *= gain_;
      lower[i] = std::fmin(below, 0.0);
      upper[i] = std::fmax(above, 0.0);
    }
  }

 private:
  std::vector<int> qpos_, dofs_;
  std::vector<double> low_, high_;
  double gain_;
};

}  // namespace

std::unique_ptr<LimitKernel> joint_position_limit(std::vector<int> qpos, std::vector<int> dofs,
                                                  std::vector<double> low,
                                                  std::vector<double> high, double gain) {
  return std::make_unique<JointPositionLimit>(std::move(qpos), std::move(dofs), std::move(low),
                                              std::move(high), gain);
}

}  // namespace qpik
