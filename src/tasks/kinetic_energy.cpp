// KineticEnergyTask: e = 0, J = Lᵀ with M(q) = L Lᵀ (mj_crb, M e_j by mj_mulM, mju_cholFactor),
// so its term is ½ c² Δqᵀ M(q) Δq.
#include "core.h"

namespace qpik {
namespace {

class KineticEnergyTask final : public TaskKernel {
 public:
  KineticEnergyTask(int nv, std::vector<double> cost, double smallest_pivot)
      : TaskKernel(std::move(cost), 1.0, true),
        factor_(nv * nv),
        unit_(nv, 0.0),
        column_(nv),
        smallest_pivot_(smallest_pivot) {}

  void error(const State& state, double* error) override { mju_zero(error, state.model->nv); }

  void jacobian(const State& state, const double*, double* jacobian) override {
    const int nv = state.model->nv;
    mj_crb(state.model, state.data);
    for (int j = 0; j < nv; ++j) {  // M's column j
      unit_[j] = 1.0;
      mj_mulM(state.model, state.data, column_.data(), unit_.data());
      unit_[j] = 0.0;
      for (int i = 0; i < nv; ++i) factor_[i * nv + j] = column_[i];
    }
    mju_cholFactor(factor_.data(), nv, smallest_pivot_);  // L in the lower triangle
    for (int i = 0; i < nv; ++i) {
      for (int j = 0; j < nv; ++j) jacobian[i * nv + j] = j < i ? 0.0 : factor_[j * nv + i];
    }
  }

 private:
  std::vector<double> factor_, unit_, column_;  // M, then L (nv x nv); e_j; M e_j
  double smallest_pivot_;
};

std::unique_ptr<TaskKernel> make(const Parameters& p, const mjModel* m) {
  return std::make_unique<KineticEnergyTask>(m->nv, p.doubles("cost", m->nv),
                                             p.number("smallest_pivot"));
}

QPIK_TASK_KERNEL("kinetic_energy", make);

}  // namespace
}  // namespace qpik
