/* The integration loop of decoupled's "native" engine (decoupled/compiled/native.py).
 *
 * Included after the generated code, which defines
 *   NX, NS                          state and logged-signal sizes,
 *   derivatives(p, t, x, xdot)      the loop's equations ẋ = f(t, x),
 *   derivatives_and_signals(p, t, x, xdot, y)
 *                                   the same and what is logged at every step,
 *   reported_outputs(p, t, x, y)    what is read between chunks and at the end.
 *
 * advance_to() is Drake's Simulator::AdvanceTo for this one system, written
 * after drake/systems/analysis (IntegratorBase::IntegrateNoFurtherThanTime,
 * StepOnceErrorControlledAtMost, CalcAdjustedStepSize, the RungeKutta3 and
 * RungeKutta5 steps; RungeKutta2 and ExplicitEuler at fixed steps): the same
 * stage formulas in the same order, the same step-size control (std::min and
 * std::max as fmin and fmax: a NaN accuracy is refused before) and the same step boundaries (the
 * timed events at k * event_period and the boundary time), so that the two
 * take the same steps and give the same numbers.
 *
 * Arithmetic as Drake's on a Diagram's state (a Supervector, whose
 * PlusEqScaled sums the scaled terms first, x += (0 + k1 s1 + k2 s2 + ...));
 * error estimates accumulate term by term, as Drake's ScaleAndAddToVector.
 */
#include <math.h>

enum { T, IDEAL, STEPS, EVALS, MAX_STEP, ACCURACY, MIN_STEP, SCHEME, FIXED, EVENT_PERIOD,
       FAILED_STEP, LOGGED, K1_VALID, NUM_SETTINGS };
enum { OK = 0, LOG_FULL = -1, BELOW_MINIMUM = -2, PAUSED = -3 };
enum { STEPS_PER_CALL = 65536 };  /* then back to Python, where signals are handled */

/* ẋ at the start of a step: computed with the last logged sample, at this
   very (t0, x0), unless the state has changed since (it has not on a retry
   of a rejected step). The values are those of derivatives(); the count of
   evaluations stays Drake's, which evaluates it again. */
static void first_derivative(const double* p, const double* s, double t0, const double* x0,
                             const double* k1_start, double* k) {
  if (s[K1_VALID] != 0) {
    for (int i = 0; i < NX; ++i) k[i] = k1_start[i];
  } else {
    derivatives(p, t0, x0, k);
  }
}

/* xc1 and the error estimate of one step of size h from (t0, x0). */
static void step_rk3(const double* p, double* s, const double* k1_start, double t0,
                     const double* x0, double h, double* x1, double* err) {
  double k0[NX], ka[NX], xs[NX];
  first_derivative(p, s, t0, x0, k1_start, k0);
  for (int i = 0; i < NX; ++i) xs[i] = x0[i] + (h / 2) * k0[i];
  derivatives(p, t0 + h / 2, xs, ka);
  for (int i = 0; i < NX; ++i) xs[i] = x0[i] + (0.0 + k0[i] * (-h) + ka[i] * (2 * h));
  double kb[NX];
  derivatives(p, t0 + h, xs, kb);
  const double h6 = h / 6.0;
  for (int i = 0; i < NX; ++i) {
    x1[i] = x0[i] + (0.0 + k0[i] * h6 + ka[i] * (4 * h6) + kb[i] * h6);
    err[i] = fabs(x0[i] + h * ka[i] - x1[i]);
  }
  s[EVALS] += 3;
}

static void step_rk5(const double* p, double* s, const double* k1_start, double t0,
                     const double* x0, double h, double* x1, double* err) {
  static const double a21 = 1.0 / 5, a31 = 3.0 / 40, a32 = 9.0 / 40, a41 = 44.0 / 45,
                      a42 = -56.0 / 15, a43 = 32.0 / 9, a51 = 19372.0 / 6561,
                      a52 = -25360.0 / 2187, a53 = 64448.0 / 6561, a54 = -212.0 / 729,
                      a61 = 9017.0 / 3168, a62 = -355.0 / 33, a63 = 46732.0 / 5247,
                      a64 = 49.0 / 176, a65 = -5103.0 / 18656, a71 = 35.0 / 384,
                      a73 = 500.0 / 1113, a74 = 125.0 / 192, a75 = -2187.0 / 6784,
                      a76 = 11.0 / 84, d1 = 5179.0 / 57600, d3 = 7571.0 / 16695,
                      d4 = 393.0 / 640, d5 = -92097.0 / 339200, d6 = 187.0 / 2100,
                      d7 = 1.0 / 40;
  double k1[NX], k2[NX], k3[NX], k4[NX], k5[NX], k6[NX], k7[NX], xs[NX];
  first_derivative(p, s, t0, x0, k1_start, k1);
  for (int i = 0; i < NX; ++i) xs[i] = x0[i] + (0.0 + k1[i] * (a21 * h));
  derivatives(p, t0 + (1.0 / 5) * h, xs, k2);
  for (int i = 0; i < NX; ++i) xs[i] = x0[i] + (0.0 + k1[i] * (a31 * h) + k2[i] * (a32 * h));
  derivatives(p, t0 + (3.0 / 10) * h, xs, k3);
  for (int i = 0; i < NX; ++i)
    xs[i] = x0[i] + (0.0 + k1[i] * (a41 * h) + k2[i] * (a42 * h) + k3[i] * (a43 * h));
  derivatives(p, t0 + (4.0 / 5) * h, xs, k4);
  for (int i = 0; i < NX; ++i)
    xs[i] = x0[i] + (0.0 + k1[i] * (a51 * h) + k2[i] * (a52 * h) + k3[i] * (a53 * h) +
                     k4[i] * (a54 * h));
  derivatives(p, t0 + (8.0 / 9) * h, xs, k5);
  for (int i = 0; i < NX; ++i)
    xs[i] = x0[i] + (0.0 + k1[i] * (a61 * h) + k2[i] * (a62 * h) + k3[i] * (a63 * h) +
                     k4[i] * (a64 * h) + k5[i] * (a65 * h));
  derivatives(p, t0 + h, xs, k6);
  for (int i = 0; i < NX; ++i)
    x1[i] = x0[i] + (0.0 + k1[i] * (a71 * h) + k3[i] * (a73 * h) + k4[i] * (a74 * h) +
                     k5[i] * (a75 * h) + k6[i] * (a76 * h));
  derivatives(p, t0 + h, x1, k7);
  for (int i = 0; i < NX; ++i) {
    double e = 0.0;
    e = e + ((a71 - d1) * h) * k1[i];
    e = e + ((a73 - d3) * h) * k3[i];
    e = e + ((a74 - d4) * h) * k4[i];
    e = e + ((a75 - d5) * h) * k5[i];
    e = e + ((a76 - d6) * h) * k6[i];
    e = e + ((-d7) * h) * k7[i];
    err[i] = fabs(e);
  }
  s[EVALS] += 7;
}

static void step_rk2(const double* p, double* s, const double* k1_start, double t0,
                     const double* x0, double h, double* x1) {
  double k0[NX], ka[NX];
  first_derivative(p, s, t0, x0, k1_start, k0);
  for (int i = 0; i < NX; ++i) x1[i] = x0[i] + h * k0[i];
  derivatives(p, t0 + h, x1, ka);
  for (int i = 0; i < NX; ++i) x1[i] = x1[i] + (0.0 + ka[i] * (h / 2) + k0[i] * (-h / 2));
  s[EVALS] += 2;
}

static void step_euler(const double* p, double* s, const double* k1_start, double t0,
                       const double* x0, double h, double* x1) {
  double k[NX];
  first_derivative(p, s, t0, x0, k1_start, k);
  for (int i = 0; i < NX; ++i) x1[i] = x0[i] + h * k[i];
  s[EVALS] += 1;
}

static void take_step(const double* p, double* s, const double* k1_start, double t0,
                      const double* x0, double h, double* x1, double* err) {
  const int scheme = (int)s[SCHEME];
  if (scheme == 5) step_rk5(p, s, k1_start, t0, x0, h, x1, err);
  else if (scheme == 3) step_rk3(p, s, k1_start, t0, x0, h, x1, err);
  else if (scheme == 2) step_rk2(p, s, k1_start, t0, x0, h, x1);
  else step_euler(p, s, k1_start, t0, x0, h, x1);
}

static double working_minimum(const double* s, double t) {
  const double smart = fmax(1e-14, fabs(t) * 1e-14);
  return fmax(smart, s[MIN_STEP]);
}

/* CalcAdjustedStepSize: (succeeded, next step size); < 0 on a minimum-step violation. */
static int adjust(const double* s, double t, double err, double taken, int* at_minimum,
                  double* next) {
  const int order = (int)s[SCHEME];
  const double accuracy = s[ACCURACY];
  double h;
  if (isnan(err) || isinf(err)) {
    *next = 0.1 * taken;
    return 0;
  }
  h = err == 0 ? 5.0 * taken : 0.9 * taken * pow(accuracy / err, 1.0 / order);
  if (h > taken) {
    *at_minimum = 0;
    if (h < 1.2 * taken) h = taken;
  }
  if (h < taken && *at_minimum) {
    *next = taken;
    return 1;
  }
  if (h < taken) {
    if (err <= accuracy) h = taken;
    else h = fmin(h, 0.9 * taken);
  }
  h = fmin(h, 5.0 * taken);
  h = fmax(h, 0.1 * taken);
  if (!isnan(s[MAX_STEP])) h = fmin(h, s[MAX_STEP]);
  const double minimum = working_minimum(s, t);
  if (h < minimum && h < taken) {
    *next = h;
    return BELOW_MINIMUM;
  }
  h = fmax(h, minimum);
  if (h == minimum) {
    *at_minimum = 1;
    if (h < taken) {
      *next = h;
      return 0;
    }
  }
  *next = h;
  return h >= taken;
}

/* StepOnceErrorControlledAtMost(h_max): 1 if the step taken was h_max, 0 if
   shorter, or an error code. x and s[T] are advanced. */
static int error_controlled_step(const double* p, double* s, double* x, const double* k1_start,
                                 double h_max) {
  const double t0 = s[T];
  double x1[NX], err[NX];
  double h = isnan(s[IDEAL]) ? 0.1 * s[MAX_STEP] : s[IDEAL];
  int at_minimum = 0;
  for (;;) {
    int limited = 0;
    if (h_max < 0.95 * h) {
      limited = 1;
      h = h_max;
    } else if (h_max < 1.001 * h) {
      h = h_max;
    }
    h = fmin(h, s[MAX_STEP]);
    take_step(p, s, k1_start, t0, x, h, x1, err);
    double norm = 0.0;
    int not_a_number = 0;
    for (int i = 0; i < NX; ++i) {
      if (isnan(err[i])) not_a_number = 1;
      else if (err[i] > norm) norm = err[i];
    }
    if (not_a_number) norm = NAN;
    double next;
    /* the working minimum at the context's time, t0 + h after the step */
    const int succeeded = adjust(s, t0 + h, norm, h, &at_minimum, &next);
    if (succeeded < 0) {
      s[FAILED_STEP] = next;
      return succeeded;
    }
    if (succeeded) {
      if (!limited) s[IDEAL] = next;
      s[K1_VALID] = 0;
      for (int i = 0; i < NX; ++i) x[i] = x1[i];
      s[T] = t0 + h;
      return h == h_max;
    }
    h = next;
  }
}

/* Logs the signals at (t, x), keeping ẋ there for the next step. */
static void log_step(const double* p, double* s, const double* x, double* k1_start,
                     double* log_t, double* log_y, long n) {
  log_t[n] = s[T];
  derivatives_and_signals(p, s[T], x, k1_start, log_y + n * NS);
  s[K1_VALID] = 1;
}

/* The loop's equations at (t, x), for tests and inspection. */
void evaluate(const double* p, double t, const double* x, double* xdot, double* y) {
  derivatives_and_signals(p, t, x, xdot, y);
}

/* The reported outputs at (t, x). */
void outputs(const double* p, double t, const double* x, double* y) {
  reported_outputs(p, t, x, y);
}

/* Logs the initial sample (Simulator::Initialize's per-step publish).
   k1_start: room for NX values, kept between calls. */
long initialize(const double* p, double* x, double* s, double* k1_start, double* log_t,
                double* log_y) {
  s[IDEAL] = NAN;
  log_step(p, s, x, k1_start, log_t, log_y, 0);
  s[LOGGED] = 1;
  return OK;
}

/* Advances to `boundary`, logging after every step (s[LOGGED] samples so
   far); returns OK, LOG_FULL (the log needs room: call again with more, the
   run goes on where it stopped), or an error code (the time and state stay
   at the last step). */
long advance_to(const double* p, double* x, double* s, double* k1_start, double boundary,
                double* log_t, double* log_y, long capacity) {
  long taken = 0;
  while (s[T] < boundary) {
    if ((long)s[LOGGED] >= capacity) return LOG_FULL;
    if (taken++ == STEPS_PER_CALL) return PAUSED;
    const double t0 = s[T];
    /* IntegrateNoFurtherThanTime(publish = the next timed event, update = ∞,
       boundary). */
    const double period = s[EVENT_PERIOD];
    double event = INFINITY;
    if (period > 0) {  /* LeafSystem's GetNextSampleTime, offset 0 */
      const double k = ceil((t0 - 0.0) / period);
      event = 0.0 + k * period;
      if (event <= t0) event = 0.0 + (k + 1) * period;
    }
    double target = event;
    int reached_boundary = 0;
    if (boundary < target) {
      target = boundary;
      reached_boundary = 1;
    }
    const double max_h = s[MAX_STEP];
    if ((reached_boundary && t0 + max_h < target) ||
        (!reached_boundary && t0 + max_h * 1.01 < target))
      target = t0 + max_h;
    const double h = target - t0;
    int full_step = 1;
    if (s[FIXED] != 0) {
      double x1[NX], err[NX];
      take_step(p, s, k1_start, t0, x, h, x1, err);
      s[K1_VALID] = 0;
      for (int i = 0; i < NX; ++i) x[i] = x1[i];
      s[T] = t0 + h;
    } else {
      full_step = error_controlled_step(p, s, x, k1_start, h);
      if (full_step < 0) return full_step;
    }
    s[STEPS] += 1;
    if (full_step || s[T] >= target) s[T] = target;
    log_step(p, s, x, k1_start, log_t, log_y, (long)s[LOGGED]);
    s[LOGGED] += 1;
  }
  return OK;
}
