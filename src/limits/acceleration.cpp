// AccelerationLimit: |dq − dq_prev| ≤ a dt², widened to meet the other limits' box [l, u]:
// min(dq_prev − a dt², u) ≤ dq ≤ max(dq_prev + a dt², l); unbounded without a previous step.
#include <limits>

#include "core.h"

namespace qpik {
namespace {

class AccelerationLimit final : public LimitKernel {
 public:
  AccelerationLimit(std::vector<int> dofs, std::vector<double> max_acceleration)
      : dofs_(std::move(dofs)), max_acceleration_(std::move(max_acceleration)) {}

  int bounded() const override { return static_cast<int>(dofs_.size()); }
  const int* dofs() const override { return dofs_.data(); }
  bool yields() const override { return true; }

  void yielding_bounds(const State& state, const double* box_lower, const double* box_upper,
                       double* lower, double* upper) override {
    constexpr double kInfinity = std::numeric_limits<double>::infinity();
    for (int i = 0; i < bounded(); ++i) {
      if (state.previous == nullptr) {
        lower[i] = -kInfinity, upper[i] = kInfinity;
        continue;
      }
      const int dof = dofs_[i];
      const double reach = max_acceleration_[i] * state.dt * state.dt;
      lower[i] = std::fmin(state.previous[dof] - reach, box_upper[dof]);
      upper[i] = std::fmax(state.previous[dof] + reach, box_lower[dof]);
    }
  }

 private:
  std::vector<int> dofs_;
  std::vector<double> max_acceleration_;
};

std::unique_ptr<LimitKernel> make(const Parameters& p, const mjModel*) {
  std::vector<int> dofs = p.ints("dofs");
  const int count = static_cast<int>(dofs.size());
  return std::make_unique<AccelerationLimit>(std::move(dofs),
                                             p.doubles("max_acceleration", count));
}

QPIK_LIMIT_KERNEL("acceleration", make);

}  // namespace
}  // namespace qpik
