// ComTask: e = c_target − c(q), c the world body's subtree centre of mass, J = ∂c/∂q.
#include "core.h"

namespace qpik {
namespace {

class ComTask final : public TaskKernel {
 public:
  ComTask(std::vector<double> cost, double gain) : TaskKernel(std::move(cost), gain, false) {}

  void set_target(const double* values, int size) override {  // the point [m], world frame
    expect_target(size, 3);
    mju_copy3(target_, values);
  }

  bool goal_error(const State& state, double* scratch, double* errors) override {
    return frame_goal_error(state, scratch, errors);
  }

  void error(const State& state, double* error) override {
    mju_sub3(error, target_, state.data->subtree_com);
  }

  void jacobian(const State& state, const double*, double* jacobian) override {
    com_jacobian(state.model, state.data, jacobian);
  }

 private:
  double target_[3] = {0, 0, 0};
};

std::unique_ptr<TaskKernel> make(const Parameters& p, const mjModel*) {
  return std::make_unique<ComTask>(p.doubles("cost", 3), p.number("gain"));
}

QPIK_TASK_KERNEL("com", make);

}  // namespace
}  // namespace qpik
