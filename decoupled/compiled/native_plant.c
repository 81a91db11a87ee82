/* An arm's rigid-body dynamics for decoupled's native engine
 * (decoupled/compiled/native_arm.py), inlined in a generated loop's code after
 *   NB, NV       the bodies (other than the world) and the generalized velocities,
 *   NM           = NV, and solve_spd(m, b): b <- m^-1 b by Cholesky.
 *
 * The bodies form a tree, in topological order, each on a joint with at most one
 * degree of freedom (weld, revolute or prismatic) to its parent; q and v have NV
 * entries each (q̇ = v). Each body's dynamics are written in its joint's child frame
 * M (fixed in the body); spatial vectors are [angular; linear], as in Featherstone,
 * Rigid Body Dynamics Algorithms (2008) and Drake:
 *   c = C(q, v) v − τg(q): the recursive Newton–Euler algorithm with zero joint
 *       accelerations and the base accelerating at −g (RBDA table 5.1);
 *   M(q): the composite-rigid-body algorithm (RBDA table 6.2), plus each joint's
 *       reflected rotor inertia on the diagonal;
 * and plant_dynamics() turns the applied generalized forces b into v̇ = M⁻¹ (b − c).
 *
 * The plant's parameters (BODY_SIZE numbers per body, then the gravity vector in the
 * world frame and NV reflected inertias):
 *   parent (−1: the world), type (0 weld, 1 revolute, 2 prismatic), dof (its index in
 *   v), axis[3] (in M), R[9] (row-major) and r[3]: M's orientation and origin in the
 *   parent's M frame (the world frame for the world) at q = 0, and the body's 6×6
 *   spatial inertia about M's origin, expressed in M (row-major).
 * All of it is checked against the MultibodyPlant's own CalcTimeDerivatives when a
 * loop is built.
 */

enum { BODY_SIZE = 54 };

/* R = R0 · Rot(a, angle) (a unit) */
static void rotate_about(const double* R0, const double* a, double angle, double* R) {
  const double c = cos(angle), s = sin(angle), k = 1.0 - c;
  const double x = a[0], y = a[1], z = a[2];
  const double Q[9] = {c + x * x * k,     x * y * k - z * s, x * z * k + y * s,
                       y * x * k + z * s, c + y * y * k,     y * z * k - x * s,
                       z * x * k - y * s, z * y * k + x * s, c + z * z * k};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      R[3 * i + j] = R0[3 * i] * Q[j] + R0[3 * i + 1] * Q[3 + j] + R0[3 * i + 2] * Q[6 + j];
}

/* X (6×6, row-major): motion vectors from parent to child coordinates, for the
   child frame at orientation R and origin r in the parent frame:
   X = [E 0; −E [r]× E], E = Rᵀ. */
static void plucker(const double* R, const double* r, double* X) {
  double E[9], Er[9];
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) E[3 * i + j] = R[3 * j + i];
  /* E [r]×, [r]× = [0 −r2 r1; r2 0 −r0; −r1 r0 0] */
  for (int i = 0; i < 3; ++i) {
    const double* e = E + 3 * i;
    Er[3 * i + 0] = e[1] * r[2] - e[2] * r[1];
    Er[3 * i + 1] = e[2] * r[0] - e[0] * r[2];
    Er[3 * i + 2] = e[0] * r[1] - e[1] * r[0];
  }
  for (int i = 0; i < 36; ++i) X[i] = 0.0;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      X[6 * i + j] = E[3 * i + j];
      X[6 * (i + 3) + j + 3] = E[3 * i + j];
      X[6 * (i + 3) + j] = -Er[3 * i + j];
    }
}

static void mat6_vec(const double* A, const double* x, double* y) {
  for (int i = 0; i < 6; ++i) {
    double s = 0.0;
    for (int j = 0; j < 6; ++j) s += A[6 * i + j] * x[j];
    y[i] = s;
  }
}

static void mat6t_vec(const double* A, const double* x, double* y) {  /* y = Aᵀ x */
  for (int i = 0; i < 6; ++i) {
    double s = 0.0;
    for (int j = 0; j < 6; ++j) s += A[6 * j + i] * x[j];
    y[i] = s;
  }
}

static void cross3(const double* a, const double* b, double* c) {
  c[0] = a[1] * b[2] - a[2] * b[1];
  c[1] = a[2] * b[0] - a[0] * b[2];
  c[2] = a[0] * b[1] - a[1] * b[0];
}

/* v ×m m (motion cross product) and v ×f f (force cross product) */
static void cross_motion(const double* v, const double* m, double* out) {
  double a[3], b[3];
  cross3(v, m, out);
  cross3(v, m + 3, a);
  cross3(v + 3, m, b);
  for (int i = 0; i < 3; ++i) out[3 + i] = a[i] + b[i];
}

static void cross_force(const double* v, const double* f, double* out) {
  double a[3], b[3];
  cross3(v, f, a);
  cross3(v + 3, f + 3, b);
  for (int i = 0; i < 3; ++i) out[i] = a[i] + b[i];
  cross3(v, f + 3, out + 3);
}

/* b (NV, in: applied generalized forces) <- v̇. */
static void plant_dynamics(const double* restrict pp, const double* restrict q,
                           const double* restrict v, double* restrict b) {
  double X[NB][36], S[NB][6], vel[NB][6], acc[NB][6], f[NB][6];
  double Ic[NB][36], H[NV * NV], c[NV];
  const double* gravity = pp + NB * BODY_SIZE;
  const double* reflected = gravity + 3;
  for (int i = 0; i < NB; ++i) {
    const double* body = pp + i * BODY_SIZE;
    const int parent = (int)body[0], type = (int)body[1], dof = (int)body[2];
    const double* axis = body + 3;
    const double* R0 = body + 6;
    const double* r0 = body + 15;
    double R[9], r[3] = {r0[0], r0[1], r0[2]};
    for (int k = 0; k < 9; ++k) R[k] = R0[k];
    for (int k = 0; k < 6; ++k) S[i][k] = 0.0;
    if (type == 1) {
      rotate_about(R0, axis, q[dof], R);
      for (int k = 0; k < 3; ++k) S[i][k] = axis[k];
    } else if (type == 2) {
      for (int k = 0; k < 3; ++k)
        r[k] += (R0[3 * k] * axis[0] + R0[3 * k + 1] * axis[1] + R0[3 * k + 2] * axis[2]) *
                q[dof];
      for (int k = 0; k < 3; ++k) S[i][3 + k] = axis[k];
    }
    plucker(R, r, X[i]);
    double parent_vel[6] = {0, 0, 0, 0, 0, 0};
    double parent_acc[6] = {0, 0, 0, -gravity[0], -gravity[1], -gravity[2]};
    if (parent >= 0)
      for (int k = 0; k < 6; ++k) {
        parent_vel[k] = vel[parent][k];
        parent_acc[k] = acc[parent][k];
      }
    mat6_vec(X[i], parent_vel, vel[i]);
    mat6_vec(X[i], parent_acc, acc[i]);
    if (type != 0) {
      double sq[6], vxs[6];
      for (int k = 0; k < 6; ++k) sq[k] = S[i][k] * v[dof];
      for (int k = 0; k < 6; ++k) vel[i][k] += sq[k];
      cross_motion(vel[i], sq, vxs);
      for (int k = 0; k < 6; ++k) acc[i][k] += vxs[k];
    }
    const double* inertia = body + 18;
    double ia[6], iv[6], vxiv[6];
    mat6_vec(inertia, acc[i], ia);
    mat6_vec(inertia, vel[i], iv);
    cross_force(vel[i], iv, vxiv);
    for (int k = 0; k < 6; ++k) f[i][k] = ia[k] + vxiv[k];
    for (int k = 0; k < 36; ++k) Ic[i][k] = inertia[k];
  }
  for (int i = NB - 1; i >= 0; --i) {
    const double* body = pp + i * BODY_SIZE;
    const int parent = (int)body[0], type = (int)body[1], dof = (int)body[2];
    if (type != 0) {
      double s = 0.0;
      for (int k = 0; k < 6; ++k) s += S[i][k] * f[i][k];
      c[dof] = s;
    }
    if (parent >= 0) {
      double fp[6], XtI[36];
      mat6t_vec(X[i], f[i], fp);
      for (int k = 0; k < 6; ++k) f[parent][k] += fp[k];
      /* Ic[parent] += Xᵀ Ic X */
      for (int a = 0; a < 6; ++a)
        for (int col = 0; col < 6; ++col) {
          double s = 0.0;
          for (int k = 0; k < 6; ++k) s += X[i][6 * k + a] * Ic[i][6 * k + col];
          XtI[6 * a + col] = s;
        }
      for (int a = 0; a < 6; ++a)
        for (int col = 0; col < 6; ++col) {
          double s = 0.0;
          for (int k = 0; k < 6; ++k) s += XtI[6 * a + k] * X[i][6 * k + col];
          Ic[parent][6 * a + col] += s;
        }
    }
  }
  for (int k = 0; k < NV * NV; ++k) H[k] = 0.0;
  for (int i = 0; i < NB; ++i) {
    const double* body = pp + i * BODY_SIZE;
    if ((int)body[1] == 0) continue;
    const int dof = (int)body[2];
    double F[6], G[6];
    mat6_vec(Ic[i], S[i], F);
    double s = 0.0;
    for (int k = 0; k < 6; ++k) s += S[i][k] * F[k];
    H[dof * NV + dof] = s + reflected[dof];
    int j = i;
    while ((int)pp[j * BODY_SIZE] >= 0) {
      mat6t_vec(X[j], F, G);
      for (int k = 0; k < 6; ++k) F[k] = G[k];
      j = (int)pp[j * BODY_SIZE];
      const double* above = pp + j * BODY_SIZE;
      if ((int)above[1] == 0) continue;
      const int other = (int)above[2];
      double h = 0.0;
      for (int k = 0; k < 6; ++k) h += S[j][k] * F[k];
      H[dof * NV + other] = h;
      H[other * NV + dof] = h;
    }
  }
  for (int k = 0; k < NV; ++k) b[k] -= c[k];
  solve_spd(H, b);
}
