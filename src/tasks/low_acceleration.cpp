// LowAccelerationTask: e = Δq_{k−1}, J = I (both 0 without a previous step), so its term is
// ½‖D (Δq − Δq_{k−1})‖², D = diag(cost).
#include "core.h"

namespace qpik {
namespace {

class LowAccelerationTask final : public TaskKernel {
 public:
  explicit LowAccelerationTask(std::vector<double> cost) : TaskKernel(std::move(cost), 1.0, true) {}

  void error(const State& state, double* error) override {
    const int nv = state.model->nv;
    if (state.previous == nullptr) {
      mju_zero(error, nv);
    } else {
      mju_copy(error, state.previous, nv);
    }
  }

  void jacobian(const State& state, const double*, double* jacobian) override {
    const int nv = state.model->nv;
    mju_zero(jacobian, nv * nv);
    if (state.previous == nullptr) return;
    for (int i = 0; i < nv; ++i) jacobian[i * nv + i] = 1.0;
  }
};

std::unique_ptr<TaskKernel> make(const Parameters& p, const mjModel* m) {
  return std::make_unique<LowAccelerationTask>(p.doubles("cost", m->nv));
}

QPIK_TASK_KERNEL("low_acceleration", make);

}  // namespace
}  // namespace qpik
