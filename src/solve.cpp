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

// Position: the largest norm of the frame goals' weighed rows 0-2; orientation: of their rows
// 3-5, and |η| of the headings that weigh it (cost > 0). Rows of cost 0 are free.
void goal_errors(Plan& plan, const Goals& goals, double* errors, double* scratch) {
  const State state{plan.model(), plan.data(), 0.0};
  double position = 0.0, orientation = 0.0;
  for (int index : goals.frames) {
    TaskKernel& task = plan.task(index);
    task.error(state, scratch);
    position = std::fmax(position, task.weighed_norm(scratch, 0, 3));
    orientation = std::fmax(orientation, task.weighed_norm(scratch, 3, 6));
  }
  for (int index : goals.headings) {
    const TaskKernel& task = plan.task(index);
    if (task.rows() > 0) {
      orientation = std::fmax(orientation, std::fabs(heading_error(task, state)));
    }
  }
  errors[0] = position, errors[1] = orientation;
}

}  // namespace qpik
