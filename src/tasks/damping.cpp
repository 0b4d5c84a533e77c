// DampingTask: e = 0, J = I, so its term is ½‖D Δq‖², D = diag(cost).
#include "core.h"

namespace qpik {
namespace {

class DampingTask final : public TaskKernel {
 public:
  explicit DampingTask(std::vector<double> cost) : TaskKernel(std::move(cost), 1.0, true) {}

  void error(const State& state, double* error) override { mju_zero(error, state.model->nv); }

  void jacobian(const State& state, const double*, double* jacobian) override {
    const int nv = state.model->nv;
    mju_zero(jacobian, nv * nv);
    for (int i = 0; i < nv; ++i) jacobian[i * nv + i] = 1.0;
  }
};

std::unique_ptr<TaskKernel> make(const Parameters& p, const mjModel* m) {
  return std::make_unique<DampingTask>(p.doubles("cost", m->nv));
}

QPIK_TASK_KERNEL("damping", make);

}  // namespace
}  // namespace qpik
