/* cranedyn render: the report as a list of blocks (headings, paragraphs,
 * tables, figures) that two back ends lay out: PDF pages with cairo
 * (report_pdf.c) and one self-contained HTML file (report_html.c). The
 * content of a run's and a study's report is built in report_run.c and
 * report_study.c, so both formats print the same texts and numbers. */
#ifndef CD_REPORT_INT_H
#define CD_REPORT_INT_H

#include <stddef.h>

#include "cdrender.h"

typedef enum { RB_HEADING, RB_PARA, RB_TABLE, RB_FIGURE, RB_FIELDS, RB_TOC } rb_kind;

enum { RD_MAX_COLS = 24 };

typedef struct {
  rb_kind kind;
  int level;       /* heading: 1 section, 2 subsection */
  char *text;      /* heading (numbered), paragraph, caption (numbered) */
  int ncol, ncell; /* table / fields: cells row by row, row 0 = header
                      (fields: no header, pairs of name and value) */
  char **cell;
  char align[RD_MAX_COLS]; /* 'l' or 'r' per column */
  unsigned char *png;      /* figure (owned) */
  size_t len;
  int pw, ph;   /* px of the PNG */
  double width; /* share of the text width the figure spans */
  int warn;     /* paragraph: drawn as a warning box */
} rblock;

typedef struct {
  rblock *b;
  int n, cap, oom;
  char title[200];    /* report title */
  char subtitle[240]; /* crane or study name */
  char header[120];   /* running head of the PDF pages */
  char footer[120];   /* left of the page number (spec hash) */
  int nsec, nsub, ntab, nfig;
} rdoc;

void rdoc_init(rdoc *d);
void rdoc_free(rdoc *d);
/* A numbered heading ("2.1 Drive forces"). */
void rdoc_heading(rdoc *d, int level, const char *fmt, ...) __attribute__((format(printf, 3, 4)));
/* A paragraph (warn: a highlighted note). */
void rdoc_para(rdoc *d, int warn, const char *fmt, ...) __attribute__((format(printf, 3, 4)));
/* Starts a table with a numbered caption ("Table 3: ..."); align holds one
 * 'l' or 'r' per column; then rdoc_cell for the header and every row. */
void rdoc_table(rdoc *d, const char *align, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
/* Starts a list of name / value pairs (the title block). */
void rdoc_fields(rdoc *d);
/* The table of contents: every heading with its page (PDF) or link (HTML). */
void rdoc_toc(rdoc *d);
/* Appends a cell to the last table or field list. */
void rdoc_cell(rdoc *d, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
/* A figure of PNG bytes (taken over, freed by the document) spanning
 * `width` of the text width, with a numbered caption. */
void rdoc_figure(rdoc *d, unsigned char *png, size_t len, double width, const char *fmt, ...)
    __attribute__((format(printf, 5, 6)));
/* The document as PDF (A4 pages, numbered) or HTML bytes; 0 ok, -3 failure. */
int rdoc_pdf(const rdoc *d, unsigned char **out, size_t *len);
int rdoc_html(const rdoc *d, unsigned char **out, size_t *len);

/* Numbers as the report prints them (the stated rounding): */
/* N or N m as kN / kN m with 3 decimals (1 N). */
const char *rdoc_kn(char *buf, double v);
/* "%.3f" (s, m, ratios, degrees); "-" for non-finite values. */
const char *rdoc_f3(char *buf, double v);
/* A value of any size with 4 significant digits ("5.000e+05"). */
const char *rdoc_g4(char *buf, double v);
enum { RD_NUM = 40 };
/* The paragraph stating units and rounding (every report prints it). */
extern const char *const rdoc_conventions;

/* Document of one run / of a study (content only). 0 ok, -3 no memory. */
int rdoc_build_run(rdoc *d, cd_renderer *r, const cd_model *m, const cd_result *res,
                   const cd_report_modes *modes, const cd_report_opts *o);
int rdoc_build_study(rdoc *d, cd_renderer *r, const cd_study *st, const cd_study_item *items,
                     const cd_study_item *twins, const cd_report_opts *o);

#endif
