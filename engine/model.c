/* Compiling a validated spec into the immutable model: pseudo-inertia
 * matrices with the loads merged, the coordinate map, the drives, the
 * support elements and the tracked points. */
#include "model.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* H += pseudo-inertia of a body of mass mass, centre c and inertia I (about
 * c, [Ixx Iyy Izz Ixy Ixz Iyz], products = off-diagonal entries):
 * H = [J m c; m c^T m], J = int r r^T dm = tr(I)/2 E - I + m c c^T. */
static void add_pseudo_inertia(double *H, double mass, const double c[3], const double in[6]) {
  const double I[9] = {in[0], in[3], in[4], in[3], in[1], in[5], in[4], in[5], in[2]};
  const double half_tr = 0.5 * (in[0] + in[1] + in[2]);
  for (int r = 0; r < 3; r++) {
    for (int s = 0; s < 3; s++)
      H[4 * r + s] += (r == s ? half_tr : 0) - I[3 * r + s] + mass * c[r] * c[s];
    H[4 * r + 3] += mass * c[r];
    H[12 + r] += mass * c[r];
  }
  H[15] += mass;
}

/* Position of point k in its link's frame, com points resolved to com. */
static void point_position(const cd_spec *s, int k, const double com[][3], double r[3]) {
  const cd_point_spec *pt = &s->point[k];
  for (int i = 0; i < 3; i++) r[i] = pt->is_com ? com[pt->link][i] : pt->at[i];
}

/* Mass and centre of mass of every link with its loads. Loads at a "com"
 * point sit at the centre of the rest and do not move it. */
static void link_mass_com(const cd_spec *s, double *mass, double com[][3]) {
  for (int p = 0; p < s->nlink; p++) {
    double m = s->link[p].mass, at_com = 0, mc[3];
    for (int i = 0; i < 3; i++) mc[i] = m * s->link[p].com[i];
    for (int l = 0; l < s->nload; l++) {
      const cd_point_spec *pt = &s->point[s->load[l].point];
      if (pt->link != p) continue;
      if (pt->is_com) {
        at_com += s->load[l].mass;
      } else {
        m += s->load[l].mass;
        for (int i = 0; i < 3; i++) mc[i] += s->load[l].mass * pt->at[i];
      }
    }
    for (int i = 0; i < 3; i++) com[p][i] = mc[i] / m;
    mass[p] = m + at_com;
  }
}

static const char *const base_names[6] = {"x", "y", "z", "psi", "theta", "phi"};

void cd_model_full_pose(const cd_model *m, const double *q, double *qf) {
  if (m->rigid) {
    memcpy(qf, m->qf0, 6 * sizeof(double));
    memcpy(qf + 6, q, m->nchain * sizeof(double));
  } else {
    memcpy(qf, q, m->nfull * sizeof(double));
  }
}

/* Points m's arrays into base (or, base NULL, only counts); returns the
 * bytes they take. */
static size_t layout(cd_model *m, char *base) {
  const size_t nl = (size_t)m->nlink, nf = (size_t)m->nfull, ne = 3 * (size_t)m->spec.nsde;
  const size_t np = (size_t)m->npoint;
  size_t at = 0;
  m->H = cd_take(base, &at, nl, sizeof *m->H);
  m->Io = cd_take(base, &at, nl, sizeof *m->Io);
  m->io_diag = cd_take(base, &at, nl, sizeof *m->io_diag);
  m->h_axis = cd_take(base, &at, nl, sizeof *m->h_axis);
  m->mass = cd_take(base, &at, nl, sizeof *m->mass);
  m->com = cd_take(base, &at, nl, sizeof *m->com);
  m->Fx = cd_take(base, &at, nl, sizeof *m->Fx);
  m->ca = cd_take(base, &at, nl, sizeof *m->ca);
  m->sa = cd_take(base, &at, nl, sizeof *m->sa);
  m->dh_a = cd_take(base, &at, nl, sizeof *m->dh_a);
  m->quarter = cd_take(base, &at, nl, sizeof *m->quarter);
  m->rne = cd_take(base, &at, nl, sizeof *m->rne);
  m->theta0 = cd_take(base, &at, nl, sizeof *m->theta0);
  m->d0 = cd_take(base, &at, nl, sizeof *m->d0);
  m->prismatic = cd_take(base, &at, nl, sizeof *m->prismatic);
  m->drive_q = cd_take(base, &at, nf, sizeof *m->drive_q);
  m->drive_link = cd_take(base, &at, nl, sizeof *m->drive_link);
  m->free_q = cd_take(base, &at, nf, sizeof *m->free_q);
  m->is_driven = cd_take(base, &at, nf, sizeof *m->is_driven);
  m->profile = cd_take(base, &at, nf, sizeof(const cd_profile *));
  m->qf0 = cd_take(base, &at, nf, sizeof *m->qf0);
  m->qdf0 = cd_take(base, &at, nf, sizeof *m->qdf0);
  m->el = cd_take(base, &at, ne, sizeof *m->el);
  m->slot_el = cd_take(base, &at, ne, sizeof *m->slot_el);
  m->sde_z = cd_take(base, &at, ne / 3, sizeof *m->sde_z);
  m->uni_el = cd_take(base, &at, ne, sizeof *m->uni_el);
  m->el_row = cd_take(base, &at, ne / 3, sizeof *m->el_row);
  m->spring_q = cd_take(base, &at, nl, sizeof *m->spring_q);
  m->spring_c = cd_take(base, &at, nl, sizeof *m->spring_c);
  m->spring_b = cd_take(base, &at, nl, sizeof *m->spring_b);
  m->spring_q0 = cd_take(base, &at, nl, sizeof *m->spring_q0);
  m->point_link = cd_take(base, &at, np, sizeof *m->point_link);
  m->point_at = cd_take(base, &at, np, sizeof *m->point_at);
  m->coord_name = cd_take(base, &at, nf, sizeof *m->coord_name);
  return at;
}

cd_model *cd_model_new(const cd_spec *s, cd_errors *err) {
  cd_model *m = calloc(1, sizeof *m);
  if (!m || cd_spec_copy(&m->spec, s) != 0) {
    free(m);
    if (err) cd_errors_add(err, "", "out of memory compiling the model");
    return NULL;
  }
  s = &m->spec;
  m->nlink = s->nlink;
  m->nchain = s->nlink - 1;
  m->rigid = s->support == CD_SUPPORT_RIGID;
  m->small = s->angles == CD_ANGLES_SMALL;
  m->nb = m->rigid ? 0 : 6;
  m->nq = m->nb + m->nchain;
  m->nfull = 6 + m->nchain;
  m->g = s->gravity;
  m->npoint = s->npoint;
  if (!(m->block = calloc(1, layout(m, NULL)))) {
    cd_spec_free(&m->spec);
    free(m);
    if (err) cd_errors_add(err, "", "out of memory compiling the model");
    return NULL;
  }
  layout(m, m->block);
  if (m->rigid) {
    for (int i = 0; i < 3; i++) sincos(s->base_q0[3 + i], &m->rigid_sc[i][0], &m->rigid_sc[i][1]);
    cd_rotation_zyx((const double(*)[2])m->rigid_sc, m->rigid_L);
    for (int i = 0; i < 3; i++) m->rigid_ao[i] = m->rigid_L[6 + i] * m->g;
  }

  link_mass_com(s, m->mass, m->com);
  for (int p = 0; p < s->nlink; p++) {
    const cd_link_spec *l = &s->link[p];
    add_pseudo_inertia(m->H[p], l->mass, l->com, l->inertia);
    for (int k = 0; k < s->nload; k++) {
      const cd_load_spec *ld = &s->load[k];
      if (s->point[ld->point].link != p) continue;
      double r[3];
      point_position(s, ld->point, (const double(*)[3])m->com, r);
      add_pseudo_inertia(m->H[p], ld->mass, r, ld->inertia);
    }
    const double *H = m->H[p], trJ = H[0] + H[5] + H[10];
    for (int r = 0; r < 3; r++)
      for (int c = 0; c < 3; c++) m->Io[p][3 * r + c] = (r == c ? trJ : 0) - H[4 * r + c];
    m->io_diag[p] = m->Io[p][1] == 0 && m->Io[p][2] == 0 && m->Io[p][5] == 0;
    m->h_axis[p] = -1;
    for (int a = 0; a < 3; a++)
      if (H[4 * a + 3] != 0 && H[4 * ((a + 1) % 3) + 3] == 0 && H[4 * ((a + 2) % 3) + 3] == 0)
        m->h_axis[p] = a;
    cd_rne_link *rl = &m->rne[p];
    rl->load = 2 * ((H[3] != 0) + 2 * (H[7] != 0) + 4 * (H[11] != 0)) + m->io_diag[p];
    rl->mass = H[15], rl->h[0] = H[3], rl->h[1] = H[7], rl->h[2] = H[11];
    memcpy(rl->Io, m->Io[p], sizeof rl->Io);
    if (p == 0) continue;
    /* alpha a whole multiple of 90 degrees (within rounding of the degree
     * conversion): cos and sin exactly 0 or +-1, RotX a signed permutation */
    const double nq = l->alpha / (M_PI / 2), rq = nearbyint(nq);
    double ca = cos(l->alpha), sa = sin(l->alpha);
    m->quarter[p] = -1;
    if (fabs(nq - rq) < 1e-12 && fabs(rq) < 1e6) {
      const int qt = (int)(((long)rq % 4 + 4) % 4);
      const double cq[4] = {1, 0, -1, 0}, sq[4] = {0, 1, 0, -1};
      m->quarter[p] = qt, ca = cq[qt], sa = sq[qt];
    }
    m->ca[p] = ca, m->sa[p] = sa, m->dh_a[p] = l->a;
    const double Fx[12] = {1, 0, 0, l->a, 0, ca, -sa, 0, 0, sa, ca, 0};
    memcpy(m->Fx[p], Fx, sizeof Fx);
    m->theta0[p] = l->theta;
    m->d0[p] = l->d;
    m->prismatic[p] = l->joint == CD_JOINT_PRISMATIC;
    rl->kind = 6 * (m->quarter[p] < 0 ? 4 : m->quarter[p]) +
               (m->prismatic[p] ? 4 + (l->a != 0) : (l->a != 0) + 2 * (l->d != 0));
    rl->ca = ca, rl->sa = sa, rl->a = l->a, rl->theta0 = l->theta, rl->d0 = l->d;
  }

  /* coordinates, drives, the initial full pose */
  for (int i = 0; i < 6; i++) {
    m->qf0[i] = s->base_q0[i];
    m->qdf0[i] = s->base_qd0[i];
    m->coord_name[i] = base_names[i];
  }
  if (!m->rigid)
    for (int i = 0; i < 6; i++) m->free_q[m->nfree++] = i;
  for (int p = 1; p < s->nlink; p++) {
    const cd_link_spec *l = &s->link[p];
    const int j = m->nb + p - 1;
    m->coord_name[j] = l->name;
    if (l->driven) {
      double acc;
      if (cd_profile_prepare(&m->spec.link[p].drive) != 0) {
        cd_model_free(m);
        if (err) cd_errors_add(err, "", "out of memory compiling the model");
        return NULL;
      }
      cd_profile_eval(&l->drive, 0, +1, &m->qf0[5 + p], &m->qdf0[5 + p], &acc);
      m->is_driven[j] = 1;
      m->profile[j] = &l->drive;
      m->drive_q[m->ndrive] = j;
      m->drive_link[m->ndrive++] = p;
    } else {
      m->qf0[5 + p] = l->q0;
      m->qdf0[5 + p] = l->qd0;
      m->free_q[m->nfree++] = j;
    }
    if (l->has_spring) {
      /* on a free joint it moves the joint, on a driven one it loads P */
      m->spring_q[m->nspring] = j;
      m->spring_c[m->nspring] = l->spring_c;
      m->spring_b[m->nspring] = l->spring_b;
      m->spring_q0[m->nspring++] = l->spring_q0;
    }
  }

  /* support elements, measured from the initial (given) base pose */
  for (int k = 0; k < s->nsde * 3; k++) m->slot_el[k] = -1;
  if (!m->rigid) {
    double L[9];
    cd_base_rotation(m->small, s->base_q0 + 3, L, NULL);
    /* grouped by axis, the bilateral elements of each axis first (supports.c
     * runs through them so), in the order of the SDEs within a group */
    for (int a = 0; a < 3; a++) {
      for (int u = 0; u < 2; u++) {
        for (int k = 0; k < s->nsde; k++) {
          const cd_sde_elem *e = &s->sde[k].e[a];
          if (!e->present || (e->c == 0 && e->b == 0) || !e->unilateral != !u) continue;
          const int n = m->nel++;
          m->slot_el[3 * k + a] = n;
          cd_sde_el *el = &m->el[n];
          el->sde = k, el->axis = a, el->c = e->c, el->b = e->b;
          el->unilateral = e->unilateral;
          for (int i = 0; i < 3; i++) el->p[i] = s->sde[k].at[i] + e->point[i];
          el->r0 = s->base_q0[a];
          for (int i = 0; i < 3; i++) el->r0 += L[3 * a + i] * el->p[i];
          if (!u && el->b != 0) m->el_bi_damped = 1;
        }
        if (u == 0) m->el_bi[a] = m->nel;
      }
      m->el_uni[a] = m->nel;
    }
    /* the bilateral ones by rows, lane a the axis */
    for (int r = 0; r < s->nsde; r++)
      for (int a = 0; a < 4; a++) m->el_row[r].n[a] = -1;
    for (int a = 0; a < 3; a++)
      for (int n = a ? m->el_uni[a - 1] : 0; n < m->el_bi[a]; n++) {
        const int r = n - (a ? m->el_uni[a - 1] : 0);
        cd_el_row *row = &m->el_row[r];
        const cd_sde_el *el = &m->el[n];
        for (int i = 0; i < 3; i++) row->p[i][a] = el->p[i];
        row->r0[a] = el->r0, row->c[a] = el->c, row->b[a] = el->b, row->n[a] = n;
        if (r + 1 > m->el_rows) m->el_rows = r + 1;
      }
    /* the unilateral elements in the order of the SDEs (their events) */
    for (int k = 0; k < s->nsde; k++)
      for (int a = 0; a < 3; a++)
        if (m->slot_el[3 * k + a] >= 0 && m->el[m->slot_el[3 * k + a]].unilateral)
          m->uni_el[m->nuni++] = m->slot_el[3 * k + a];
    for (int k = 0; k < s->nsde; k++)
      for (int i = 0; i < 3; i++)
        m->sde_z[k][i] = s->sde[k].at[i] + (s->sde[k].e[2].present ? s->sde[k].e[2].point[i] : 0);
  }

  for (int k = 0; k < s->npoint; k++) {
    m->point_link[k] = s->point[k].link;
    point_position(s, k, (const double(*)[3])m->com, m->point_at[k]);
  }
  m->njump = cd_drives_jumps(s, s->t_end, &m->jump);
  if (m->njump < 0) {
    cd_model_free(m);
    if (err) cd_errors_add(err, "", "out of memory compiling the model");
    return NULL;
  }
  return m;
}

void cd_model_free(cd_model *m) {
  if (!m) return;
  free(m->jump);
  free(m->block);
  cd_spec_free(&m->spec);
  free(m);
}

const cd_spec *cd_model_spec(const cd_model *m) { return &m->spec; }
int cd_model_ncoord(const cd_model *m) { return m->nq; }
int cd_model_nfull(const cd_model *m) { return m->nfull; }
const char *cd_model_coord_name(const cd_model *m, int i) {
  return i >= 0 && i < m->nq ? m->coord_name[i] : "";
}

int cd_model_frames(const cd_model *m, const double *qfull, double (*B)[12]) {
  cd_kin k;
  if (cd_kin_alloc(m, &k) != 0) return -1;
  cd_kin_frames(m, qfull, &k);
  memcpy(B, k.B, sizeof(double) * 12 * m->nlink);
  cd_kin_free(&k);
  return 0;
}

int cd_model_point(const cd_model *m, const double *qfull, int k, double r[3]) {
  cd_kin kin;
  if (cd_kin_alloc(m, &kin) != 0) return -1;
  cd_kin_frames(m, qfull, &kin);
  const double *T = kin.B[m->point_link[k]], *x = m->point_at[k];
  for (int i = 0; i < 3; i++)
    r[i] = T[F(i, 0)] * x[0] + T[F(i, 1)] * x[1] + T[F(i, 2)] * x[2] + T[F(i, 3)];
  cd_kin_free(&kin);
  return 0;
}

void cd_model_link_com(const cd_model *m, int p, double com[3], double *mass) {
  memcpy(com, m->com[p], 3 * sizeof(double));
  *mass = m->mass[p];
}
