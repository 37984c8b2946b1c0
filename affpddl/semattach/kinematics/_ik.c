/* Compiled kinematics of a serial arm: forward kinematics of a tool frame, its Jacobian, and the damped-least-squares
 * IK loop of affpddl/semattach/kinematics/dls.py (whose Python path is the reference: the same arithmetic, step for
 * step).
 *
 * A chain is a flat float64 buffer (chain.py's `Chain` packs it; the layout is HEAD and STRIDE below): the joints in
 * Pinocchio's order, each a fixed placement in its parent joint's frame (parent 0: the world) followed by its
 * motion (a revolute joint with one configuration entry, an unbounded revolute joint stored as (cos, sin), or a
 * prismatic joint) about or along a unit axis, with its limits; then the tool frame, a fixed placement in one
 * joint's frame.  Configurations are Pinocchio's vectors (nq entries), velocities nv entries.
 *
 * Plain C and the buffer protocol: no numpy headers.  Deterministic: every loop is bounded by iterations. */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <string.h>

#define MAXJ 32
#define HEAD 16   /* n, nq, nv, tool parent joint, tool placement R (9, row-major), p (3) */
#define STRIDE 22 /* kind, parent, idx_q, idx_v, aligned axis (-1: none), axis (3), R (9), p (3), lower, upper */

enum { REVOLUTE = 0, UNBOUNDED = 1, PRISMATIC = 2 };
enum { MODE_POSE = 0, MODE_POSITION = 1, MODE_AXIS = 2, MODE_ZAXIS = 3 };

typedef struct {
    double R[9];
    double p[3];
} SE3;

typedef struct {
    int n, nq, nv, tool_parent;
    SE3 tool;
    int kind[MAXJ + 1], parent[MAXJ + 1], iq[MAXJ + 1], iv[MAXJ + 1], aligned[MAXJ + 1], support[MAXJ + 1];
    double axis[MAXJ + 1][3], lo[MAXJ + 1], hi[MAXJ + 1];
    SE3 place[MAXJ + 1];
} Chain;

static void se3_mul(const SE3 *a, const SE3 *b, SE3 *out) {
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++)
            out->R[3 * i + j] = a->R[3 * i] * b->R[j] + a->R[3 * i + 1] * b->R[3 + j] + a->R[3 * i + 2] * b->R[6 + j];
        out->p[i] = a->R[3 * i] * b->p[0] + a->R[3 * i + 1] * b->p[1] + a->R[3 * i + 2] * b->p[2] + a->p[i];
    }
}

static int parse_chain(const double *c, Py_ssize_t len, Chain *ch) {
    if (len < HEAD) return -1;
    ch->n = (int)c[0];
    ch->nq = (int)c[1];
    ch->nv = (int)c[2];
    ch->tool_parent = (int)c[3];
    if (ch->n < 1 || ch->n > MAXJ || len != HEAD + STRIDE * ch->n || ch->tool_parent < 0 || ch->tool_parent > ch->n)
        return -1;
    memcpy(ch->tool.R, c + 4, 9 * sizeof(double));
    memcpy(ch->tool.p, c + 13, 3 * sizeof(double));
    for (int j = 1; j <= ch->n; j++) {
        const double *r = c + HEAD + STRIDE * (j - 1);
        ch->kind[j] = (int)r[0];
        ch->parent[j] = (int)r[1];
        ch->iq[j] = (int)r[2];
        ch->iv[j] = (int)r[3];
        ch->aligned[j] = (int)r[4];
        memcpy(ch->axis[j], r + 5, 3 * sizeof(double));
        memcpy(ch->place[j].R, r + 8, 9 * sizeof(double));
        memcpy(ch->place[j].p, r + 17, 3 * sizeof(double));
        ch->lo[j] = r[20];
        ch->hi[j] = r[21];
        int nq_j = ch->kind[j] == UNBOUNDED ? 2 : 1;
        if (ch->kind[j] < 0 || ch->kind[j] > 2 || ch->parent[j] < 0 || ch->parent[j] >= j || ch->iq[j] < 0 ||
            ch->iq[j] + nq_j > ch->nq || ch->iv[j] < 0 || ch->iv[j] >= ch->nv || ch->aligned[j] > 2)
            return -1;
    }
    for (int j = 0; j <= ch->n; j++) ch->support[j] = 0;
    for (int j = ch->tool_parent; j > 0; j = ch->parent[j]) ch->support[j] = 1;
    return 0;
}

/* The joint's own motion at q (Pinocchio's jdata.M). */
static void joint_motion(const Chain *ch, int j, const double *q, SE3 *M) {
    memset(M, 0, sizeof(SE3));
    const double *a = ch->axis[j];
    if (ch->kind[j] == PRISMATIC) {
        M->R[0] = M->R[4] = M->R[8] = 1.0;
        double d = q[ch->iq[j]];
        M->p[0] = a[0] * d, M->p[1] = a[1] * d, M->p[2] = a[2] * d;
        return;
    }
    double c, s;
    if (ch->kind[j] == UNBOUNDED) {
        c = q[ch->iq[j]], s = q[ch->iq[j] + 1];
    } else {
        c = cos(q[ch->iq[j]]), s = sin(q[ch->iq[j]]);
    }
    switch (ch->aligned[j]) {
    case 0:
        M->R[0] = 1.0, M->R[4] = c, M->R[5] = -s, M->R[7] = s, M->R[8] = c;
        break;
    case 1:
        M->R[0] = c, M->R[2] = s, M->R[4] = 1.0, M->R[6] = -s, M->R[8] = c;
        break;
    case 2:
        M->R[0] = c, M->R[1] = -s, M->R[3] = s, M->R[4] = c, M->R[8] = 1.0;
        break;
    default: { /* Rodrigues: c I + s [a]x + (1 - c) a aᵀ */
        double t = 1.0 - c;
        M->R[0] = c + t * a[0] * a[0], M->R[1] = t * a[0] * a[1] - s * a[2], M->R[2] = t * a[0] * a[2] + s * a[1];
        M->R[3] = t * a[0] * a[1] + s * a[2], M->R[4] = c + t * a[1] * a[1], M->R[5] = t * a[1] * a[2] - s * a[0];
        M->R[6] = t * a[0] * a[2] - s * a[1], M->R[7] = t * a[1] * a[2] + s * a[0], M->R[8] = c + t * a[2] * a[2];
    }
    }
}

/* World placements of every joint (oMi[1..n]) and of the tool frame. */
static void forward(const Chain *ch, const double *q, SE3 *oMi, SE3 *oMf) {
    SE3 M, liMi;
    for (int j = 1; j <= ch->n; j++) {
        joint_motion(ch, j, q, &M);
        se3_mul(&ch->place[j], &M, &liMi);
        if (ch->parent[j] > 0)
            se3_mul(&oMi[ch->parent[j]], &liMi, &oMi[j]);
        else
            oMi[j] = liMi;
    }
    if (ch->tool_parent > 0)
        se3_mul(&oMi[ch->tool_parent], &ch->tool, oMf);
    else
        *oMf = ch->tool;
}

static void cross(const double *a, const double *b, double *out) {
    out[0] = a[1] * b[2] - a[2] * b[1];
    out[1] = a[2] * b[0] - a[0] * b[2];
    out[2] = a[0] * b[1] - a[1] * b[0];
}

/* 6 x nv Jacobian (row-major) of the tool frame in the world-aligned frame at its origin: linear rows, then angular. */
static void jacobian(const Chain *ch, const SE3 *oMi, const SE3 *oMf, double *J) {
    int nv = ch->nv;
    memset(J, 0, 6 * nv * sizeof(double));
    for (int j = 1; j <= ch->n; j++) {
        if (!ch->support[j]) continue;
        const double *R = oMi[j].R, *a = ch->axis[j];
        double w[3], lin[3], t0[3], t1[3];
        for (int i = 0; i < 3; i++) w[i] = R[3 * i] * a[0] + R[3 * i + 1] * a[1] + R[3 * i + 2] * a[2];
        int k = ch->iv[j];
        if (ch->kind[j] == PRISMATIC) {
            for (int i = 0; i < 3; i++) J[i * nv + k] = w[i];
            continue;
        }
        cross(oMi[j].p, w, t0);  /* the joint's world motion: (p × w, w) */
        cross(oMf->p, w, t1);    /* shifted to the tool's origin */
        for (int i = 0; i < 3; i++) lin[i] = t0[i] - t1[i];
        for (int i = 0; i < 3; i++) J[i * nv + k] = lin[i], J[(3 + i) * nv + k] = w[i];
    }
}

/* Pinocchio's log3 (angle times axis of a rotation), its nominal and near-pi branches. */
static void log3(const double *Rin, double *out) {
    const double eps = 2.220446049250313e-16;
    const double prec = cbrt(eps); /* TaylorSeriesExpansion<double>::precision<2>() = eps^(1/3) */
    double R[9], n0, n1;
    n0 = sqrt(Rin[0] * Rin[0] + Rin[3] * Rin[3] + Rin[6] * Rin[6]);
    n1 = sqrt(Rin[1] * Rin[1] + Rin[4] * Rin[4] + Rin[7] * Rin[7]);
    double c0[3] = {Rin[0] / n0, Rin[3] / n0, Rin[6] / n0}, c1[3] = {Rin[1] / n1, Rin[4] / n1, Rin[7] / n1}, c2[3];
    cross(c0, c1, c2);
    cross(c1, c2, c0);
    for (int i = 0; i < 3; i++) R[3 * i] = c0[i], R[3 * i + 1] = c1[i], R[3 * i + 2] = c2[i];
    double tr = R[0] + R[4] + R[8];
    double cv = (tr - 1.0) / 2.0;
    if (cv >= -1.0 + prec) {
        double ae = sqrt(2.0 * (1.0 - cv) + eps * eps);
        double theta = tr <= 3.0 - prec ? (tr >= -1.0 + prec ? acos(cv) : M_PI - ae) : ae;
        double v[3] = {0.5 * (R[7] - R[5]), 0.5 * (R[2] - R[6]), 0.5 * (R[3] - R[1])};
        double n2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
        double t = theta >= prec ? theta / sin(theta) : 1.0 + n2 / 6.0 + n2 * n2 * 3.0 / 40.0;
        for (int i = 0; i < 3; i++) out[i] = t * v[i];
        return;
    }
    double val[3], best_axis[3], best_theta = 0.0;
    for (int i = 0; i < 3; i++) val[i] = 2.0 * R[4 * i] - tr + 1.0;
    int i0 = val[0] >= val[1] ? (val[0] >= val[2] ? 0 : 2) : (val[1] >= val[2] ? 1 : 2);
    {
        int i1 = (i0 + 1) % 3, i2 = (i0 + 2) % 3;
        double s = sqrt(val[i0] + eps + eps * eps) * (R[3 * i2 + i1] >= R[3 * i1 + i2] ? 1.0 : -1.0);
        double ax[3];
        ax[i0] = s / 2.0;
        ax[i1] = 1.0 / (2.0 * s) * (R[3 * i1 + i0] + R[3 * i0 + i1]);
        ax[i2] = 1.0 / (2.0 * s) * (R[3 * i2 + i0] + R[3 * i0 + i2]);
        double w = 1.0 / (2.0 * s) * (R[3 * i2 + i1] - R[3 * i1 + i2]);
        double an = sqrt(ax[0] * ax[0] + ax[1] * ax[1] + ax[2] * ax[2]);
        best_theta = 2.0 * atan2(an, w);
        for (int i = 0; i < 3; i++) best_axis[i] = ax[i] / an;
    }
    for (int i = 0; i < 3; i++) out[i] = best_theta * best_axis[i];
}

/* Pinocchio's integrate, then (clip_angles) or the bounded entries clipped (clip_entries). */
static void integrate(const Chain *ch, double *q, const double *dv) {
    for (int j = 1; j <= ch->n; j++) {
        double *x = q + ch->iq[j], w = dv[ch->iv[j]];
        if (ch->kind[j] != UNBOUNDED) {
            x[0] = x[0] + w;
            continue;
        }
        double ca = x[0], sa = x[1], co = cos(w), si = sin(w);
        double o0 = co * ca - si * sa, o1 = si * ca + co * sa;
        double k = (3.0 - (o0 * o0 + o1 * o1)) / 2.0;
        x[0] = o0 * k, x[1] = o1 * k;
    }
}

/* SO(2) log of (c, s) against (1, 0): Pinocchio's difference from the neutral configuration. */
static double so2_angle(double c, double s) {
    double tr = 2.0 * c;
    if (tr > 2.0) return 0.0;
    if (tr < -2.0) return s >= 0.0 ? M_PI : -M_PI;
    if (tr > 2.0 - 1e-2) return asin((s - -s) / 2.0);
    return s >= 0.0 ? acos(tr / 2.0) : -acos(tr / 2.0);
}

static void clip(const Chain *ch, double *q, int angles) {
    if (!angles) { /* q[bounded] = clip(q[bounded], lower, upper) */
        for (int j = 1; j <= ch->n; j++) {
            if (ch->kind[j] == UNBOUNDED) continue;
            double *x = q + ch->iq[j];
            double v = *x < ch->lo[j] ? ch->lo[j] : *x;
            *x = v > ch->hi[j] ? ch->hi[j] : v;
        }
        return;
    }
    int out = 0; /* only when a bounded joint is beyond its limits: q = from_angles(clip(to_angles(q))) */
    for (int j = 1; j <= ch->n; j++)
        if (ch->kind[j] != UNBOUNDED && (q[ch->iq[j]] < ch->lo[j] || q[ch->iq[j]] > ch->hi[j])) out = 1;
    if (!out) return;
    for (int j = 1; j <= ch->n; j++) {
        double *x = q + ch->iq[j];
        if (ch->kind[j] != UNBOUNDED) {
            double a = x[0] - 0.0;
            a = a < ch->lo[j] ? ch->lo[j] : a;
            a = a > ch->hi[j] ? ch->hi[j] : a;
            x[0] = 0.0 + a;
        } else {
            double a = so2_angle(1.0 * x[0] + 0.0 * x[1], 1.0 * x[1] - 0.0 * x[0]);
            double co = cos(a), si = sin(a);
            double o0 = co * 1.0 - si * 0.0, o1 = si * 1.0 + co * 0.0;
            double k = (3.0 - (o0 * o0 + o1 * o1)) / 2.0;
            x[0] = o0 * k, x[1] = o1 * k;
        }
    }
}

/* Solve (A) x = b for a symmetric positive definite m x m A (row-major) by Cholesky; 0 when A is not. */
static int spd_solve(double *A, double *b, int m) {
    for (int j = 0; j < m; j++) {
        double d = A[j * m + j];
        for (int k = 0; k < j; k++) d -= A[j * m + k] * A[j * m + k];
        if (!(d > 0.0)) return 0;
        d = sqrt(d);
        A[j * m + j] = d;
        for (int i = j + 1; i < m; i++) {
            double v = A[i * m + j];
            for (int k = 0; k < j; k++) v -= A[i * m + k] * A[j * m + k];
            A[i * m + j] = v / d;
        }
    }
    for (int i = 0; i < m; i++) {
        double v = b[i];
        for (int k = 0; k < i; k++) v -= A[i * m + k] * b[k];
        b[i] = v / A[i * m + i];
    }
    for (int i = m - 1; i >= 0; i--) {
        double v = b[i];
        for (int k = i + 1; k < m; k++) v -= A[k * m + i] * b[k];
        b[i] = v / A[i * m + i];
    }
    return 1;
}

typedef struct {
    int mode, max_iter, stall_window, clip; /* clip: 0 none, 1 the bounded entries, 2 through the angles */
    double w_rot, damping, tol, rot_tol, stall_ratio;
} Options;

typedef struct {
    int iterations, converged, singular;
    double pe, ang, best_pe, best_ang;
} Outcome;

/* The DLS loop of dls.py's `_python` (see dls.dls's docstring for the rules); q in: the start, out: the last
 * configuration (the converged one when converged); best_q out: the best one evaluated. */
static void dls(const Chain *ch, double *q, double *best_q, const double *gR, const double *gp, const Options *o,
                Outcome *res) {
    SE3 oMi[MAXJ + 1], oMf;
    double J[6 * MAXJ], A[36], e[6], x[6], dv[MAXJ];
    int nv = ch->nv, nq = ch->nq;
    int axis = o->mode == MODE_AXIS || o->mode == MODE_ZAXIS, col = o->mode == MODE_ZAXIS ? 2 : 0;
    int perp = col == 2 ? 0 : 2, m = o->mode == MODE_POSITION ? 3 : 6;
    double g0 = gR[col], g1 = gR[3 + col], g2 = gR[6 + col], w = o->w_rot;
    double best_f = INFINITY, mark_f = INFINITY, best_pe = INFINITY, best_ang = INFINITY, pe = INFINITY, ang = INFINITY;
    int mark_it = 0, it;
    memcpy(best_q, q, nq * sizeof(double));
    res->converged = 0, res->singular = 0;
    for (it = 0; it < o->max_iter; it++) {
        forward(ch, q, oMi, &oMf);
        const double *R = oMf.R;
        double ep[3] = {gp[0] - oMf.p[0], gp[1] - oMf.p[1], gp[2] - oMf.p[2]};
        if (o->mode == MODE_POSITION) { /* no rotation error */
            ang = 0.0;
            e[3] = e[4] = e[5] = 0.0;
        } else if (axis) {
            double a0 = R[col], a1 = R[3 + col], a2 = R[6 + col];
            double c0 = a1 * g2 - a2 * g1, c1 = a2 * g0 - a0 * g2, c2 = a0 * g1 - a1 * g0;
            double sn = sqrt(c0 * c0 + c1 * c1 + c2 * c2);
            ang = atan2(sn, a0 * g0 + a1 * g1 + a2 * g2);
            if (sn > 1e-12) {
                double k = ang / sn;
                e[3] = c0 * k, e[4] = c1 * k, e[5] = c2 * k;
            } else if (ang < 1.0) {
                e[3] = e[4] = e[5] = 0.0;
            } else {
                e[3] = R[perp] * ang, e[4] = R[3 + perp] * ang, e[5] = R[6 + perp] * ang;
            }
        } else { /* R log3(Rᵀ R_goal) */
            double Rt[9], l[3];
            for (int i = 0; i < 3; i++)
                for (int j = 0; j < 3; j++)
                    Rt[3 * i + j] = R[i] * gR[j] + R[3 + i] * gR[3 + j] + R[6 + i] * gR[6 + j];
            log3(Rt, l);
            for (int i = 0; i < 3; i++) e[3 + i] = R[3 * i] * l[0] + R[3 * i + 1] * l[1] + R[3 * i + 2] * l[2];
            ang = sqrt(e[3] * e[3] + e[4] * e[4] + e[5] * e[5]);
        }
        e[0] = ep[0], e[1] = ep[1], e[2] = ep[2];
        pe = sqrt(ep[0] * ep[0] + ep[1] * ep[1] + ep[2] * ep[2]);
        double f = pe * pe + (w * ang) * (w * ang);
        if (f < best_f) {
            best_f = f, best_pe = pe, best_ang = ang;
            memcpy(best_q, q, nq * sizeof(double));
        }
        if (pe < o->tol && ang < o->rot_tol) {
            res->converged = 1;
            it++;
            break;
        }
        if (o->stall_window > 0 && it - mark_it >= o->stall_window) {
            if (best_f > o->stall_ratio * mark_f) {
                it++;
                break;
            }
            mark_f = best_f, mark_it = it;
        }
        jacobian(ch, oMi, &oMf, J);
        if (axis) { /* rotation about the current constrained axis is free: project it out */
            double a[3] = {R[col], R[3 + col], R[6 + col]};
            for (int k = 0; k < nv; k++) {
                double d = a[0] * J[3 * nv + k] + a[1] * J[4 * nv + k] + a[2] * J[5 * nv + k];
                for (int i = 0; i < 3; i++) J[(3 + i) * nv + k] -= a[i] * d;
            }
        }
        for (int i = 3; i < 6; i++) {
            for (int k = 0; k < nv; k++) J[i * nv + k] *= w;
            e[i] *= w;
        }
        for (int i = 0; i < m; i++)
            for (int j = 0; j < m; j++) {
                double v = 0.0;
                for (int k = 0; k < nv; k++) v += J[i * nv + k] * J[j * nv + k];
                A[i * m + j] = v + (i == j ? o->damping : 0.0);
            }
        for (int i = 0; i < m; i++) x[i] = e[i];
        if (!spd_solve(A, x, m)) {
            res->singular = 1;
            it++;
            break;
        }
        for (int k = 0; k < nv; k++) {
            double v = 0.0;
            for (int i = 0; i < m; i++) v += J[i * nv + k] * x[i];
            dv[k] = v;
        }
        integrate(ch, q, dv);
        if (o->clip) clip(ch, q, o->clip == 2);
    }
    res->iterations = it;
    res->pe = pe, res->ang = ang, res->best_pe = best_pe, res->best_ang = best_ang;
}

/* ------------------------------------------------------------------------------------------------ Python API */
typedef struct {
    Py_buffer view;
    int held;
} Buf;

static int get_doubles(PyObject *obj, Buf *b, int writable, Py_ssize_t want, const char *what) {
    int flags = PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0);
    b->held = 0;
    if (PyObject_GetBuffer(obj, &b->view, flags) < 0) return -1;
    b->held = 1;
    if (b->view.itemsize != 8 || b->view.format == NULL || strcmp(b->view.format, "d") != 0) {
        PyErr_Format(PyExc_TypeError, "%s must be a contiguous float64 array", what);
        return -1;
    }
    if (want >= 0 && b->view.len / 8 != want) {
        PyErr_Format(PyExc_ValueError, "%s must hold %zd values, not %zd", what, want, b->view.len / 8);
        return -1;
    }
    return 0;
}

static void release(Buf *b) {
    if (b->held) PyBuffer_Release(&b->view);
    b->held = 0;
}

static int load_chain(PyObject *obj, Chain *ch) {
    Buf b;
    if (get_doubles(obj, &b, 0, -1, "chain") < 0) {
        release(&b);
        return -1;
    }
    int bad = parse_chain((const double *)b.view.buf, b.view.len / 8, ch);
    release(&b);
    if (bad) {
        PyErr_SetString(PyExc_ValueError, "not a packed kinematic chain");
        return -1;
    }
    return 0;
}

static PyObject *py_fk(PyObject *self, PyObject *args) {
    (void)self;
    PyObject *chain, *qo, *outo;
    Chain ch;
    Buf q = {0}, out = {0};
    SE3 oMi[MAXJ + 1], oMf;
    if (!PyArg_ParseTuple(args, "OOO:fk", &chain, &qo, &outo) || load_chain(chain, &ch) < 0) return NULL;
    if (get_doubles(qo, &q, 0, ch.nq, "q") < 0 || get_doubles(outo, &out, 1, 16, "out") < 0) goto fail;
    forward(&ch, (const double *)q.view.buf, oMi, &oMf);
    double *T = (double *)out.view.buf;
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++) T[4 * i + j] = oMf.R[3 * i + j];
        T[4 * i + 3] = oMf.p[i];
    }
    T[12] = T[13] = T[14] = 0.0, T[15] = 1.0;
    release(&q), release(&out);
    Py_RETURN_NONE;
fail:
    release(&q), release(&out);
    return NULL;
}

static PyObject *py_jacobian(PyObject *self, PyObject *args) {
    (void)self;
    PyObject *chain, *qo, *outo;
    Chain ch;
    Buf q = {0}, out = {0};
    SE3 oMi[MAXJ + 1], oMf;
    if (!PyArg_ParseTuple(args, "OOO:jacobian", &chain, &qo, &outo) || load_chain(chain, &ch) < 0) return NULL;
    if (get_doubles(qo, &q, 0, ch.nq, "q") < 0 || get_doubles(outo, &out, 1, 6 * ch.nv, "out") < 0) goto fail;
    forward(&ch, (const double *)q.view.buf, oMi, &oMf);
    jacobian(&ch, oMi, &oMf, (double *)out.view.buf);
    release(&q), release(&out);
    Py_RETURN_NONE;
fail:
    release(&q), release(&out);
    return NULL;
}

static PyObject *py_dls(PyObject *self, PyObject *args) {
    (void)self;
    PyObject *chain, *qo, *bo, *go;
    Chain ch;
    Options o;
    Outcome r;
    Buf q = {0}, b = {0}, g = {0};
    if (!PyArg_ParseTuple(args, "OOOOiddddiidi:dls", &chain, &qo, &bo, &go, &o.mode, &o.w_rot, &o.damping, &o.tol,
                          &o.rot_tol, &o.max_iter, &o.stall_window, &o.stall_ratio, &o.clip) ||
        load_chain(chain, &ch) < 0)
        return NULL;
    if (o.mode < 0 || o.mode > 3 || !(o.damping > 0.0) || o.clip < 0 || o.clip > 2) {
        PyErr_SetString(PyExc_ValueError, "dls: mode must be 0..3, clip 0..2 and damping > 0");
        return NULL;
    }
    if (get_doubles(qo, &q, 1, ch.nq, "q") < 0 || get_doubles(bo, &b, 1, ch.nq, "q_best") < 0 ||
        get_doubles(go, &g, 0, 16, "goal") < 0)
        goto fail;
    const double *gv = (const double *)g.view.buf; /* a 4x4 pose, row-major */
    double gR[9], gp[3];
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++) gR[3 * i + j] = gv[4 * i + j];
        gp[i] = gv[4 * i + 3];
    }
    dls(&ch, (double *)q.view.buf, (double *)b.view.buf, gR, gp, &o, &r);
    release(&q), release(&b), release(&g);
    return Py_BuildValue("iddidd", r.iterations, r.pe, r.ang, r.converged, r.best_pe, r.best_ang);
fail:
    release(&q), release(&b), release(&g);
    return NULL;
}

/* near(chain, q, layout, fixed, npairs) -> the sorted indices of the collision pairs whose boxes come within
 * `reach` of each other at q: collisions.PairScreen.candidates computed here (broadphase.py packs its tables).
 * layout: nrows, then per row its joint id, its box's centre (3) and half extents (3) in the joint's frame; then
 *   the table's cells (rows x (fixed geometries + rows)): start, end into `order`; then `order` (pair indices).
 * fixed: nfixed, reach, then the fixed geometries' world boxes lo (3), hi (3) each, then the pairs of fixed
 *   geometries only that are near (count, indices). */
static PyObject *py_near(PyObject *self, PyObject *args) {
    PyObject *chain, *qo, *lo_, *fo;
    Py_ssize_t npairs;
    Chain ch;
    Buf q = {0}, L = {0}, F = {0};
    SE3 oMi[MAXJ + 1], oMf;
    char *mark = NULL;
    PyObject *out = NULL;
    (void)self;
    if (!PyArg_ParseTuple(args, "OOOOn:near", &chain, &qo, &lo_, &fo, &npairs) || load_chain(chain, &ch) < 0)
        return NULL;
    if (get_doubles(qo, &q, 0, ch.nq, "q") < 0 || get_doubles(lo_, &L, 0, -1, "layout") < 0 ||
        get_doubles(fo, &F, 0, -1, "fixed") < 0)
        goto done;
    const double *l = (const double *)L.view.buf, *f = (const double *)F.view.buf;
    Py_ssize_t nl = L.view.len / 8, nf_len = F.view.len / 8;
    int nrows = nl > 0 ? (int)l[0] : -1, nfix = nf_len > 1 ? (int)f[0] : -1;
    if (nrows < 0 || nrows > MAXJ || nfix < 0 || npairs < 0) goto bad;
    Py_ssize_t ncol = nfix + nrows, ncells = nrows * ncol;
    Py_ssize_t cells_at = 1 + 7 * (Py_ssize_t)nrows, order_at = cells_at + 2 * ncells;
    if (nl < order_at || nf_len < 2 + 6 * (Py_ssize_t)nfix + 1) goto bad;
    double reach = f[1];
    double lo[2 * MAXJ + 1][3], hi[2 * MAXJ + 1][3];
    forward(&ch, (const double *)q.view.buf, oMi, &oMf);
    for (int r = 0; r < nrows; r++) { /* the joint's box in the world: centre R c + t, half extents |R| h */
        const double *row = l + 1 + 7 * r;
        int j = (int)row[0];
        if (j < 1 || j > ch.n) goto bad;
        const double *R = oMi[j].R;
        for (int i = 0; i < 3; i++) {
            double c = R[3 * i] * row[1] + R[3 * i + 1] * row[2] + R[3 * i + 2] * row[3] + oMi[j].p[i];
            double h = fabs(R[3 * i]) * row[4] + fabs(R[3 * i + 1]) * row[5] + fabs(R[3 * i + 2]) * row[6];
            lo[r][i] = c - h, hi[r][i] = c + h;
        }
    }
    mark = PyMem_Calloc(npairs > 0 ? npairs : 1, 1);
    if (mark == NULL) {
        PyErr_NoMemory();
        goto done;
    }
    const double *flo = f + 2, *fhi = f + 2 + 3 * nfix;
    for (int r = 0; r < nrows; r++)
        for (Py_ssize_t c = 0; c < ncol; c++) {
            const double *olo = c < nfix ? flo + 3 * c : lo[c - nfix], *ohi = c < nfix ? fhi + 3 * c : hi[c - nfix];
            int meet = 1;
            for (int i = 0; i < 3 && meet; i++) meet = lo[r][i] <= ohi[i] + reach && olo[i] <= hi[r][i] + reach;
            if (!meet) continue;
            Py_ssize_t cell = r * ncol + c;
            Py_ssize_t a = (Py_ssize_t)l[cells_at + cell], b = (Py_ssize_t)l[cells_at + ncells + cell];
            if (a < 0 || b > nl - order_at) goto bad;
            for (Py_ssize_t k = a; k < b; k++) {
                Py_ssize_t pi = (Py_ssize_t)l[order_at + k];
                if (pi < 0 || pi >= npairs) goto bad;
                mark[pi] = 1;
            }
        }
    Py_ssize_t ns_at = 2 + 6 * (Py_ssize_t)nfix, ns = (Py_ssize_t)f[ns_at];
    if (ns < 0 || nf_len < ns_at + 1 + ns) goto bad;
    for (Py_ssize_t k = 0; k < ns; k++) {
        Py_ssize_t pi = (Py_ssize_t)f[ns_at + 1 + k];
        if (pi < 0 || pi >= npairs) goto bad;
        mark[pi] = 1;
    }
    out = PyList_New(0);
    for (Py_ssize_t k = 0; out != NULL && k < npairs; k++) {
        if (!mark[k]) continue;
        PyObject *v = PyLong_FromSsize_t(k);
        if (v == NULL || PyList_Append(out, v) < 0) Py_CLEAR(out);
        Py_XDECREF(v);
    }
    goto done;
bad:
    PyErr_SetString(PyExc_ValueError, "near: inconsistent screen tables");
done:
    PyMem_Free(mark);
    release(&q), release(&L), release(&F);
    return out;
}

static PyMethodDef methods[] = {
    {"fk", py_fk, METH_VARARGS, "fk(chain, q, out): the tool frame's 4x4 world pose at q, into out (16 float64)."},
    {"jacobian", py_jacobian, METH_VARARGS,
     "jacobian(chain, q, out): the tool frame's 6 x nv Jacobian at q (world-aligned at the tool; linear rows "
     "first), into out (row-major float64)."},
    {"dls", py_dls, METH_VARARGS,
     "dls(chain, q, q_best, goal, mode, w_rot, damping, tol, rot_tol, max_iter, stall_window, stall_ratio, clip) "
     "-> (iterations, position error, rotation error, converged, best position error, best rotation error): damped "
     "least squares from q (overwritten with the last configuration; q_best with the best) to goal (a 4x4 pose, "
     "row-major float64)."},
    {"near", py_near, METH_VARARGS,
     "near(chain, q, layout, fixed, npairs) -> the sorted indices of the collision pairs whose boxes meet at q "
     "(collisions.PairScreen.candidates; broadphase.py packs the tables)."},
    {NULL, NULL, 0, NULL}};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_ik", "Compiled kinematics for affpddl.semattach.kinematics.dls.",
                                    -1, methods, NULL, NULL, NULL, NULL};

PyMODINIT_FUNC PyInit__ik(void) { return PyModule_Create(&module); }
