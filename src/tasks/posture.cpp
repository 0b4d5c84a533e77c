// PostureTask: e = q_target ⊖ q (mj_differentiatePos), J = I.
#include "core.h"

namespace qpik {
namespace {

class PostureTask final : public TaskKernel {
 public:
  PostureTask(int nq, std::vector<double> cost, double gain)
      : TaskKernel(std::move(cost), gain, true), target_(nq) {}

  void set_target(const double* q) {
    mju_copy(target_.data(), q, static_cast<int>(target_.size()));
  }

  void error(const State& state, double* error) override {
    mj_differentiatePos(state.model, error, 1.0, state.data->qpos, target_.data());
  }

  void jacobian(const State& state, const double*, double* jacobian) override {
    const int nv = state.model->nv;
    mju_zero(jacobian, nv * nv);
    for (int i = 0; i < nv; ++i) jacobian[i * nv + i] = 1.0;
  }

 private:
  std::vector<double> target_;
};

}  // namespace

std::unique_ptr<TaskKernel> posture_task(int nq, std::vector<double> cost, double gain) {
  return std::make_unique<PostureTask>(nq, std::move(cost), gain);
}

void set_posture_target(TaskKernel& task, const double* q) {
  static_cast<PostureTask&>(task).set_target(q);
}

}  // namespace qpik
