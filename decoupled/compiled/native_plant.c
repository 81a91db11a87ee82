/* An arm's rigid-body dynamics for decoupled's native engine
 * (decoupled/compiled/native_arm.py), inlined in a generated loop's code after
 *   NB, NV       the bodies (other than the world) and the generalized velocities.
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
 * and plant_dynamics() turns the applied generalized forces b into v̇ = M⁻¹ (b − c),
 * bounded to ±1e300 (NaN: 1e300) as every derivative of a compiled loop is;
 * inverse_dynamics() gives a computed-torque controller's τ for its own model.
 *
 * A tree's parameters (TREE_SIZE numbers: BODY_SIZE per body, then the gravity vector
 * in the world frame, NV reflected inertias and NV joint damping coefficients; the loop
 * applies the plant's damping itself, inverse_dynamics() the controller model's):
 *   parent (−1: the world), type (0 weld, 1 revolute, 2 prismatic), dof (its index in
 *   v), axis[3] (in M), R[9] (row-major) and r[3]: M's orientation and origin in the
 *   parent's M frame (the world frame for the world) at q = 0, and the body's spatial
 *   inertia about M's origin, expressed in M, [A B; Bᵀ m·1]: A[9], B[9] (row-major), m.
 * All of it is checked against the MultibodyPlant's own CalcTimeDerivatives when a
 * loop is built.
 *
 * A Plücker transform from a parent frame P to a child frame C at orientation R and
 * origin r in P is kept as (R, r): motion vectors go to C as [Rᵀω; Rᵀ(v − r × ω)],
 * forces back to P as [R n + r × (R f); R f], and a spatial inertia back to P as
 *   A' − B'[r]× + [r]×B'ᵀ − m[r]×[r]×,  B' + m[r]×,  m   (A' = R A Rᵀ, B' = R B Rᵀ).
 */

enum { BODY_SIZE = 37, TREE_SIZE = NB * BODY_SIZE + 3 + 2 * NV };

/* m y = b in place (m: NV × NV, symmetric positive definite) by Cholesky, m = L Lᵀ;
   a matrix that is not positive definite gives NaN, which the integrator rejects. */
static void solve_spd(double* restrict m, double* restrict b) {
  for (int j = 0; j < NV; ++j) {
    double d = m[j * NV + j];
    for (int k = 0; k < j; ++k) d -= m[j * NV + k] * m[j * NV + k];
    d = d > 0 ? sqrt(d) : NAN;
    m[j * NV + j] = d;
    for (int i = j + 1; i < NV; ++i) {
      double s = m[i * NV + j];
      for (int k = 0; k < j; ++k) s -= m[i * NV + k] * m[j * NV + k];
      m[i * NV + j] = s / d;
    }
  }
  for (int i = 0; i < NV; ++i) {
    double s = b[i];
    for (int k = 0; k < i; ++k) s -= m[i * NV + k] * b[k];
    b[i] = s / m[i * NV + i];
  }
  for (int i = NV - 1; i >= 0; --i) {
    double s = b[i];
    for (int k = i + 1; k < NV; ++k) s -= m[k * NV + i] * b[k];
    b[i] = s / m[i * NV + i];
  }
}

typedef struct { double A[9], B[9], m; } inertia_t;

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

static void cross3(const double* a, const double* b, double* c) {
  c[0] = a[1] * b[2] - a[2] * b[1];
  c[1] = a[2] * b[0] - a[0] * b[2];
  c[2] = a[0] * b[1] - a[1] * b[0];
}

static void mul3(const double* R, const double* x, double* y) {      /* y = R x */
  for (int i = 0; i < 3; ++i) y[i] = R[3 * i] * x[0] + R[3 * i + 1] * x[1] + R[3 * i + 2] * x[2];
}

static void mul3t(const double* R, const double* x, double* y) {     /* y = Rᵀ x */
  for (int i = 0; i < 3; ++i) y[i] = R[i] * x[0] + R[3 + i] * x[1] + R[6 + i] * x[2];
}

/* motion vector m from the parent's coordinates to the child's */
static void motion_to_child(const double* R, const double* r, const double* m, double* out) {
  double rw[3], d[3];
  cross3(r, m, rw);
  for (int k = 0; k < 3; ++k) d[k] = m[3 + k] - rw[k];
  mul3t(R, m, out);
  mul3t(R, d, out + 3);
}

/* force f from the child's coordinates to the parent's */
static void force_to_parent(const double* R, const double* r, const double* f, double* out) {
  double lin[3], rl[3];
  mul3(R, f + 3, lin);
  mul3(R, f, out);
  cross3(r, lin, rl);
  for (int k = 0; k < 3; ++k) {
    out[k] += rl[k];
    out[3 + k] = lin[k];
  }
}

/* I x for a spatial inertia I = [A B; Bᵀ m·1] */
static void inertia_times(const inertia_t* I, const double* x, double* out) {
  for (int i = 0; i < 3; ++i) {
    out[i] = I->A[3 * i] * x[0] + I->A[3 * i + 1] * x[1] + I->A[3 * i + 2] * x[2] +
             I->B[3 * i] * x[3] + I->B[3 * i + 1] * x[4] + I->B[3 * i + 2] * x[5];
    out[3 + i] = I->B[i] * x[0] + I->B[3 + i] * x[1] + I->B[6 + i] * x[2] + I->m * x[3 + i];
  }
}

static void mat3_mul(const double* X, const double* Y, double* Z) {  /* Z = X Y */
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      Z[3 * i + j] = X[3 * i] * Y[j] + X[3 * i + 1] * Y[3 + j] + X[3 * i + 2] * Y[6 + j];
}

static void mat3_mul_t(const double* X, const double* Y, double* Z) {  /* Z = X Yᵀ */
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      Z[3 * i + j] = X[3 * i] * Y[3 * j] + X[3 * i + 1] * Y[3 * j + 1] +
                     X[3 * i + 2] * Y[3 * j + 2];
}

/* sum += the child's inertia I expressed in the parent's frame */
static void add_inertia_to_parent(const double* R, const double* r, const inertia_t* I,
                                  inertia_t* sum) {
  double T[9], A[9], B[9];
  const double S[9] = {0, -r[2], r[1], r[2], 0, -r[0], -r[1], r[0], 0};   /* [r]× */
  mat3_mul(R, I->A, T);
  mat3_mul_t(T, R, A);
  mat3_mul(R, I->B, T);
  mat3_mul_t(T, R, B);
  double BS[9], SBt[9], SS[9];
  mat3_mul(B, S, BS);
  mat3_mul_t(S, B, SBt);
  mat3_mul(S, S, SS);
  for (int k = 0; k < 9; ++k) {
    sum->A[k] += A[k] - BS[k] + SBt[k] - I->m * SS[k];
    sum->B[k] += B[k] + I->m * S[k];
  }
  sum->m += I->m;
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

/* The recursive Newton–Euler algorithm: c = M(q) a + C(q, v) v − τg(q) (a = NULL: zero
   accelerations), leaving each body's joint transform (R, r), motion subspace S and
   composite spatial inertia Ic for the composite-rigid-body algorithm. */
static void newton_euler(const double* restrict pp, const double* restrict q,
                         const double* restrict v, const double* restrict a,
                         double R[NB][9], double r[NB][3], double S[NB][6],
                         inertia_t Ic[NB], double* restrict c) {
  double vel[NB][6], acc[NB][6], f[NB][6];
  const double* gravity = pp + NB * BODY_SIZE;
  for (int i = 0; i < NB; ++i) {
    const double* body = pp + i * BODY_SIZE;
    const int parent = (int)body[0], type = (int)body[1], dof = (int)body[2];
    const double* axis = body + 3;
    const double* R0 = body + 6;
    const double* r0 = body + 15;
    for (int k = 0; k < 9; ++k) R[i][k] = R0[k];
    for (int k = 0; k < 3; ++k) r[i][k] = r0[k];
    for (int k = 0; k < 6; ++k) S[i][k] = 0.0;
    if (type == 1) {
      rotate_about(R0, axis, q[dof], R[i]);
      for (int k = 0; k < 3; ++k) S[i][k] = axis[k];
    } else if (type == 2) {
      double step[3];
      mul3(R0, axis, step);
      for (int k = 0; k < 3; ++k) r[i][k] += step[k] * q[dof];
      for (int k = 0; k < 3; ++k) S[i][3 + k] = axis[k];
    }
    const double zero[6] = {0, 0, 0, 0, 0, 0};
    const double base[6] = {0, 0, 0, -gravity[0], -gravity[1], -gravity[2]};
    motion_to_child(R[i], r[i], parent >= 0 ? vel[parent] : zero, vel[i]);
    motion_to_child(R[i], r[i], parent >= 0 ? acc[parent] : base, acc[i]);
    if (type != 0) {
      double sq[6], vxs[6];
      for (int k = 0; k < 6; ++k) sq[k] = S[i][k] * v[dof];
      for (int k = 0; k < 6; ++k) vel[i][k] += sq[k];
      cross_motion(vel[i], sq, vxs);
      for (int k = 0; k < 6; ++k) acc[i][k] += vxs[k];
      if (a != 0)
        for (int k = 0; k < 6; ++k) acc[i][k] += S[i][k] * a[dof];
    }
    const double* in = body + 18;
    for (int k = 0; k < 9; ++k) {
      Ic[i].A[k] = in[k];
      Ic[i].B[k] = in[9 + k];
    }
    Ic[i].m = in[18];
    double ia[6], iv[6], vxiv[6];
    inertia_times(&Ic[i], acc[i], ia);
    inertia_times(&Ic[i], vel[i], iv);
    cross_force(vel[i], iv, vxiv);
    for (int k = 0; k < 6; ++k) f[i][k] = ia[k] + vxiv[k];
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
      double fp[6];
      force_to_parent(R[i], r[i], f[i], fp);
      for (int k = 0; k < 6; ++k) f[parent][k] += fp[k];
      add_inertia_to_parent(R[i], r[i], &Ic[i], &Ic[parent]);
    }
  }
}

/* τ = M(q) a + C(q, v) v − τg(q) + D v, the reflected rotor inertia in M: the
   inverse dynamics of a computed-torque controller's model (Drake's
   InverseDynamicsController adds its model's joint damping D v). */
static void inverse_dynamics(const double* restrict pp, const double* restrict q,
                             const double* restrict v, const double* restrict a,
                             double* restrict tau) {
  double R[NB][9], r[NB][3], S[NB][6];
  inertia_t Ic[NB];
  const double* reflected = pp + NB * BODY_SIZE + 3;
  const double* damping = reflected + NV;
  newton_euler(pp, q, v, a, R, r, S, Ic, tau);
  for (int k = 0; k < NV; ++k) tau[k] += reflected[k] * a[k] + damping[k] * v[k];
}

/* b (NV, in: applied generalized forces) <- v̇. */
static void plant_dynamics(const double* restrict pp, const double* restrict q,
                           const double* restrict v, double* restrict b) {
  double R[NB][9], r[NB][3], S[NB][6];
  inertia_t Ic[NB];
  double H[NV * NV], c[NV];
  const double* reflected = pp + NB * BODY_SIZE + 3;
  newton_euler(pp, q, v, 0, R, r, S, Ic, c);
  for (int k = 0; k < NV * NV; ++k) H[k] = 0.0;
  for (int i = 0; i < NB; ++i) {
    const double* body = pp + i * BODY_SIZE;
    if ((int)body[1] == 0) continue;
    const int dof = (int)body[2];
    double F[6], G[6];
    inertia_times(&Ic[i], S[i], F);
    double s = 0.0;
    for (int k = 0; k < 6; ++k) s += S[i][k] * F[k];
    H[dof * NV + dof] = s + reflected[dof];
    int j = i;
    while ((int)pp[j * BODY_SIZE] >= 0) {
      force_to_parent(R[j], r[j], F, G);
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
  /* bounded as every other derivative (decoupled.compiled.guards): NaN -> 1e300 */
  for (int k = 0; k < NV; ++k) b[k] = drake_max(-1e300, drake_min(1e300, b[k]));
}
