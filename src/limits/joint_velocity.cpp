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

std::unique_ptr<LimitKernel> make(const Parameters& p, const mjModel*) {
  std::vector<int> dofs = p.ints("dofs");
  const int count = static_cast<int>(dofs.size());
  return std::make_unique<JointVelocityLimit>(std::move(dofs), p.doubles("max_velocity", count));
}

QPIK_LIMIT_KERNEL("joint_velocity", make);

}  // namespace
}  // namespace qpik
