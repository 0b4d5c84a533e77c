// JointVelocityLimit: |dq| ≤ v_max dt.
#include "core.h"

namespace qpik {
namespace {

class JointVelocityLimit final : public LimitKernel {
 public:
  JointVelocityLimit(std::vector<int> dofs, std::vector<double> max_velocity)
      : dofs_(std::move(dofs)), max_velocity_(std::move(max_velocity)) {}

  int bounded() const override { return static_cast<int>(dofs_.size()); }
  const int* dofs() const override { return dofs_.data(); }

  void bounds(const State& state, double* lower, double* upper) override {
    for (int i = 0; i < bounded(); ++i) {
      upper[i] = max_velocity_[i] * state.dt;
      lower[i] = -upper[i];
    }
  }

 private:
  std::vector<int> dofs_;
  std::vector<double> max_velocity_;
};

}  // namespace

std::unique_ptr<LimitKernel> joint_velocity_limit(std::vector<int> dofs,
                                                  std::vector<double> max_velocity) {
  return std::make_unique<JointVelocityLimit>(std::move(dofs), std::move(max_velocity));
}

}  // namespace qpik
