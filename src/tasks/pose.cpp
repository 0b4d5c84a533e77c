// PoseTask: e = [p_target − p; log(R_target Rᵀ)], J = [J_p; J_r⁻¹(e_R) J_ω].
#include <cmath>

#include "core.h"

namespace qpik {
namespace {

class PoseTask final : public TaskKernel {
 public:
  PoseTask(int kind, int id, std::vector<double> cost, double gain, bool has_orientation)
      : TaskKernel(std::move(cost), gain, false),
        frame_{kind, id},
        has_orientation_(has_orientation) {}

  // The 4x4 target (PoseTask.transform_target_to_world), row-major: its translation, and its
  // rotation's quaternion as se3.transform_and_quaternion makes it.
  void set_target(const double* values, int size) override {
    expect_target(size, 16);
    const double* t = values;
    const double rotation[9] = {t[0], t[1], t[2], t[4], t[5], t[6], t[8], t[9], t[10]};
    position_[0] = t[3], position_[1] = t[7], position_[2] = t[11];
    mju_mat2Quat(quaternion_, rotation);
  }

  bool goal_error(const State& state, double* scratch, double* errors) override {
    return frame_goal_error(state, scratch, errors);
  }

  void error(const State& state, double* error) override {
    const double* position;
    const double* rotation;
    frame_.pose(state.data, &position, &rotation);
    mju_sub3(error, position_, position);
    orientation_error(quaternion_, rotation, error + 3);
  }

  void jacobian(const State& state, const double* error, double* jacobian) override {
    const int nv = state.model->nv;
    if (!has_orientation_) {
      frame_.jacobian(state, jacobian, jacobian + 3 * nv);
      return;
    }
    angular_.resize(3 * nv);  // sized on the first step only
    frame_.jacobian(state, jacobian, angular_.data());
    double inverse[9];
    right_jacobian_inverse(error + 3, inverse);
    mju_mulMatMat(jacobian + 3 * nv, inverse, angular_.data(), 3, 3, nv);
  }

 private:
  Frame frame_;
  bool has_orientation_;
  double position_[3] = {0, 0, 0};
  double quaternion_[4] = {1, 0, 0, 0};
  std::vector<double> angular_;
};

std::unique_ptr<TaskKernel> make(const Parameters& p, const mjModel*) {
  return std::make_unique<PoseTask>(p.integer("kind"), p.integer("id"), p.doubles("cost", 6),
                                    p.number("gain"), p.flag("has_orientation"));
}

QPIK_TASK_KERNEL("pose", make);

}  // namespace
}  // namespace qpik
