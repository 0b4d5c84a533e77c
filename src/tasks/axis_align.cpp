// AxisAlignTask: e = d − a with a = R a_local, J = −[a]× J_ω (column j: J_ω,j × a).
#include <cmath>

#include "core.h"

namespace qpik {
namespace {

class AxisAlignTask final : public TaskKernel {
 public:
  AxisAlignTask(int nv, int kind, int id, const std::vector<double>& axis, std::vector<double> cost,
                double gain)
      : TaskKernel(std::move(cost), gain, false), frame_{kind, id}, linear_(3 * nv),
        angular_(3 * nv) {
    mju_copy3(axis_, axis.data());
  }

  // AxisAlignTask.direction (3)
  void set_target(const double* values, int size) override {
    expect_target(size, 3);
    mju_copy3(direction_, values);
  }

  // (0, θ): AxisTask.goal_error
  bool goal_error(const State& state, double* scratch, double* errors) override {
    errors[0] = 0.0;
    errors[1] = 0.0;
    if (rows() < size()) return true;
    error(state, scratch);
    double axis[3], direction[3], cross[3];
    world_axis(state, axis);
    mju_add3(direction, scratch, axis);
    mju_cross(cross, axis, direction);
    errors[1] = std::atan2(std::sqrt(mju_dot3(cross, cross)), mju_dot3(axis, direction));
    return true;
  }

  void error(const State& state, double* error) override {
    double axis[3];
    world_axis(state, axis);
    mju_sub3(error, direction_, axis);
  }

  void jacobian(const State& state, const double*, double* jacobian) override {
    const int nv = state.model->nv;
    double axis[3];
    world_axis(state, axis);
    frame_.jacobian(state, linear_.data(), angular_.data());
    for (int j = 0; j < nv; ++j) {
      const double w[3] = {angular_[j], angular_[nv + j], angular_[2 * nv + j]};
      double column[3];
      mju_cross(column, w, axis);
      for (int i = 0; i < 3; ++i) jacobian[i * nv + j] = column[i];
    }
  }

 private:
  void world_axis(const State& state, double* axis) const {
    const double* position;
    const double* rotation;
    frame_.pose(state.data, &position, &rotation);
    mju_mulMatVec3(axis, rotation, axis_);
  }

  Frame frame_;
  std::vector<double> linear_, angular_;
  double axis_[3];
  double direction_[3] = {0, 0, 1};
};

std::unique_ptr<TaskKernel> make(const Parameters& p, const mjModel* m) {
  return std::make_unique<AxisAlignTask>(m->nv, p.integer("kind"), p.integer("id"),
                                         p.doubles("axis", 3), p.doubles("cost", 3),
                                         p.number("gain"));
}

QPIK_TASK_KERNEL("axis_align", make);

}  // namespace
}  // namespace qpik
