// ComTask: e = c_target − c(q), c the world body's subtree centre of mass, J = ∂c/∂q.
#include "core.h"

namespace qpik {
namespace {

class ComTask final : public TaskKernel {
 public:
  ComTask(std::vector<double> cost, double gain) : TaskKernel(std::move(cost), gain, false) {}

  void set_target(const double* xyz) { mju_copy3(target_, xyz); }

  void error(const State& state, double* error) override {
    mju_sub3(error, target_, state.data->subtree_com);
  }

  void jacobian(const State& state, const double*, double* jacobian) override {
    mj_jacSubtreeCom(state.model, state.data, jacobian, 0);
  }

 private:
  double target_[3] = {0, 0, 0};
};

}  // namespace

std::unique_ptr<TaskKernel> com_task(std::vector<double> cost, double gain) {
  return std::make_unique<ComTask>(std::move(cost), gain);
}

void set_com_target(TaskKernel& task, const double* xyz) {
  static_cast<ComTask&>(task).set_target(xyz);
}

}  // namespace qpik
