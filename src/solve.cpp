// The pieces of solve() that are not templated on the caller's random generator.
#include <time.h>

#include <cmath>

#include "core.h"

namespace qpik {

double now() {
  timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

void integrate(const mjModel* model, mjData* data, const double* dq) {
  mj_integratePos(model, data->qpos, dq, 1.0);
  mj_kinematics(model, data);
  mj_comPos(model, data);
}

// Position: ‖e_p‖ of the tasks that weigh it and the ComTasks' weighed rows; orientation: ‖e_R‖ likewise, and |η| of headings.
void goal_errors(Plan& plan, const Goals& goals, double* errors, double* scratch) {
  const State state{plan.model(), plan.data(), 0.0};
  double position = 0.0, orientation = 0.0;
  for (std::size_t i = 0; i < goals.poses.size(); ++i) {
    plan.task(goals.poses[i]).error(state, scratch);
    if (goals.position[i]) position = std::fmax(position, std::hypot(scratch[0], scratch[1], scratch[2]));
    if (goals.orientation[i])
      orientation = std::fmax(orientation, std::hypot(scratch[3], scratch[4], scratch[5]));
  }
  for (int index : goals.centres) {
    position = std::fmax(position, com_goal_error(plan.task(index), state));
  }
  for (int index : goals.headings) {
    orientation = std::fmax(orientation, std::fabs(heading_error(plan.task(index), state)));
  }
  errors[0] = position, errors[1] = orientation;
}

}  // namespace qpik
