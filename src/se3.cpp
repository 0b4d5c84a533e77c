// Frames, the centre of mass's Jacobian and the SO(3) maths the kernels share.
#include <cmath>

#include "core.h"

namespace qpik {

// J_r⁻¹(φ) = I + ½[φ]× + (1/θ² − cot(θ/2)/(2θ)) [φ]×², θ = ‖φ‖, series 1/12 + θ²/720 near 0.
void right_jacobian_inverse(const double* phi, double* out) {
  const double x = phi[0], y = phi[1], z = phi[2];
  const double squared = x * x + y * y + z * z;
  const double theta = std::sqrt(squared);
  const double coefficient = theta < 1e-4
                                 ? 1.0 / 12.0 + squared / 720.0
                                 : 1.0 / squared - 1.0 / (2.0 * theta * std::tan(0.5 * theta));
  // [φ]×² = φφᵀ − ‖φ‖² I
  const double diagonal = 1.0 - coefficient * squared;
  const double xy = coefficient * x * y, xz = coefficient * x * z, yz = coefficient * y * z;
  const double matrix[9] = {diagonal + coefficient * x * x, xy - 0.5 * z, xz + 0.5 * y,
                            xy + 0.5 * z, diagonal + coefficient * y * y, yz - 0.5 * x,
                            xz - 0.5 * y, yz + 0.5 * x, diagonal + coefficient * z * z};
  for (int i = 0; i < 9; ++i) out[i] = matrix[i];
}

void split_transform(const double* transform, double* position, double* quaternion) {
  const double* t = transform;
  const double rotation[9] = {t[0], t[1], t[2], t[4], t[5], t[6], t[8], t[9], t[10]};
  position[0] = t[3], position[1] = t[7], position[2] = t[11];
  mju_mat2Quat(quaternion, rotation);
}

// log(R_target Rᵀ) as the rotation vector of q_target q⁻¹.
void orientation_error(const double* quaternion_target, const double* rotation, double* error) {
  double quaternion[4];
  mju_mat2Quat(quaternion, rotation);
  mju_negQuat(quaternion, quaternion);
  mju_mulQuat(quaternion, quaternion_target, quaternion);
  mju_quat2Vel(error, quaternion, 1.0);
}

void Frame::pose(const mjData* d, const double** position, const double** rotation) const {
  if (kind == mjOBJ_BODY) {
    *position = d->xpos + 3 * id, *rotation = d->xmat + 9 * id;
  } else if (kind == mjOBJ_SITE) {
    *position = d->site_xpos + 3 * id, *rotation = d->site_xmat + 9 * id;
  } else {
    *position = d->geom_xpos + 3 * id, *rotation = d->geom_xmat + 9 * id;
  }
}

void Frame::jacobian(const State& state, double* linear, double* angular) const {
  if (kind == mjOBJ_BODY) {
    mj_jacBody(state.model, state.data, linear, angular, id);
  } else if (kind == mjOBJ_SITE) {
    mj_jacSite(state.model, state.data, linear, angular, id);
  } else {
    mj_jacGeom(state.model, state.data, linear, angular, id);
  }
}

std::vector<int> Frame::dofs(const mjModel* m) const {
  int body = kind == mjOBJ_BODY ? id : kind == mjOBJ_SITE ? m->site_bodyid[id] : m->geom_bodyid[id];
  while (body > 0 && m->body_dofnum[body] == 0) body = m->body_parentid[body];
  std::vector<int> dofs;
  if (body == 0) return dofs;
  for (int dof = m->body_dofadr[body] + m->body_dofnum[body] - 1; dof >= 0;
       dof = m->dof_parentid[dof]) {
    dofs.push_back(dof);
  }
  return dofs;
}

void com_jacobian(const mjModel* m, const mjData* d, double* jacobian) {
  const int nv = m->nv;
  const double total = m->body_subtreemass[0];
  for (int j = 0; j < nv; ++j) {
    const int body = m->dof_bodyid[j];
    const double* w = d->cdof + 6 * j;  // [angular; linear]
    const double* c = d->subtree_com + 3 * body;
    const double* root = d->subtree_com + 3 * m->body_rootid[body];
    const double x = c[0] - root[0], y = c[1] - root[1], z = c[2] - root[2];
    const double share = m->body_subtreemass[body] / total;
    jacobian[j] = share * (w[3] + (w[1] * z - w[2] * y));
    jacobian[nv + j] = share * (w[4] + (w[2] * x - w[0] * z));
    jacobian[2 * nv + j] = share * (w[5] + (w[0] * y - w[1] * x));
  }
}

}  // namespace qpik
