/* The report as one self-contained HTML file: the CSS in a <style> block,
 * the pictures inline as data: URIs (base64 PNG), no scripts, no external
 * references. The same blocks as the PDF, so the same texts and numbers. */
#include "report_int.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Text with <, >, &, " escaped. */
static void esc(cd_buf *b, const char *t) {
  for (; *t; t++) {
    switch (*t) {
    case '<': cd_buf_puts(b, "&lt;"); break;
    case '>': cd_buf_puts(b, "&gt;"); break;
    case '&': cd_buf_puts(b, "&amp;"); break;
    case '"': cd_buf_puts(b, "&quot;"); break;
    default: cd_buf_put(b, t, 1);
    }
  }
}

static const char *const CSS =
    "body{margin:0;background:#eef0f3;color:#1a1a1f;font:15px/1.45 'DejaVu Sans',Verdana,"
    "sans-serif}\n"
    "main{max-width:60em;margin:1.5em auto;background:#fff;padding:2.5em 3em;box-shadow:0 1px 4px "
    "#0002}\n"
    "h1{color:#173d73;font-size:1.9em;margin:0 0 .2em}\n"
    ".sub{font-size:1.1em;margin:0 0 1em;padding-bottom:.8em;border-bottom:3px solid #173d73}\n"
    "h2{color:#173d73;font-size:1.35em;margin:1.8em 0 .5em;border-bottom:1px solid #b3c2d9}\n"
    "h3{color:#173d73;font-size:1.1em;margin:1.3em 0 .4em}\n"
    "table{border-collapse:collapse;margin:.4em auto 1.4em;font-size:.85em;"
    "font-variant-numeric:tabular-nums}\n"
    "caption{caption-side:top;text-align:left;font-weight:bold;padding-bottom:.3em}\n"
    "th,td{padding:.25em .7em;white-space:nowrap}\n"
    "thead th{border-top:2px solid #222;border-bottom:1px solid #222}\n"
    "tbody tr:nth-child(even){background:#f2f4f7}\n"
    "tbody tr:last-child td{border-bottom:2px solid #222}\n"
    ".r{text-align:right}.l{text-align:left}\n"
    "table.fields{margin:0 0 1.2em;width:100%;font-size:.9em}\n"
    "table.fields th{color:#173d73;text-align:left;vertical-align:top;width:9em}\n"
    "table.fields td{white-space:normal;word-break:break-all}\n"
    "table.fields tr{border-bottom:1px solid #d1d6df;background:none}\n"
    "figure{margin:1em auto 1.6em;text-align:center}\n"
    "figure img{max-width:100%;height:auto;border:1px solid #c0c2cc}\n"
    "figcaption{color:#555;font-size:.85em;margin-top:.3em}\n"
    "nav.toc ul{list-style:none;padding:0;margin:0 0 1.5em}nav.toc li.l2{padding-left:1.5em}\n"
    "nav.toc a{color:#173d73;text-decoration:none}h2.toc{border:0}\n"
    ".warn{background:#ffeedd;border-left:4px solid #cc5a1a;color:#8c2608;font-weight:bold;"
    "padding:.5em .8em}\n"
    "@media print{body{background:#fff}main{box-shadow:none;margin:0;max-width:none}}\n";

/* A table block. */
static void table(cd_buf *b, const rblock *k) {
  const int nrow = k->ncol ? (k->ncell + k->ncol - 1) / k->ncol : 0;
  cd_buf_puts(b, "<table><caption>");
  esc(b, k->text);
  cd_buf_puts(b, "</caption>\n<thead><tr>");
  for (int c = 0; c < k->ncol && c < k->ncell; c++) {
    cd_buf_puts(b, k->align[c] == 'r' ? "<th class=\"r\">" : "<th class=\"l\">");
    esc(b, k->cell[c]);
    cd_buf_puts(b, "</th>");
  }
  cd_buf_puts(b, "</tr></thead>\n<tbody>\n");
  for (int r = 1; r < nrow; r++) {
    cd_buf_puts(b, "<tr>");
    for (int c = 0; c < k->ncol; c++) {
      const int i = r * k->ncol + c;
      cd_buf_puts(b, k->align[c] == 'r' ? "<td class=\"r\">" : "<td>");
      if (i < k->ncell) esc(b, k->cell[i]);
      cd_buf_puts(b, "</td>");
    }
    cd_buf_puts(b, "</tr>\n");
  }
  cd_buf_puts(b, "</tbody></table>\n");
}

/* The document as one HTML file. */
int rdoc_html(const rdoc *d, unsigned char **out, size_t *len) {
  *out = NULL;
  *len = 0;
  cd_buf b = {0};
  char num[64];
  cd_buf_puts(&b, "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
                  "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n"
                  "<meta name=\"generator\" content=\"cranedyn " CD_VERSION "\">\n<title>");
  esc(&b, d->title);
  cd_buf_puts(&b, " - ");
  esc(&b, d->subtitle);
  cd_buf_puts(&b, "</title>\n<style>\n");
  cd_buf_puts(&b, CSS);
  cd_buf_puts(&b, "</style>\n</head>\n<body>\n<main>\n<h1>");
  esc(&b, d->title);
  cd_buf_puts(&b, "</h1>\n<p class=\"sub\">");
  esc(&b, d->subtitle);
  cd_buf_puts(&b, "</p>\n");
  for (int i = 0; i < d->n; i++) {
    const rblock *k = &d->b[i];
    switch (k->kind) {
    case RB_TOC:
      cd_buf_puts(&b, "<nav class=\"toc\"><h2 class=\"toc\">Contents</h2>\n<ul>\n");
      for (int h = 0; h < d->n; h++) {
        if (d->b[h].kind != RB_HEADING) continue;
        snprintf(num, sizeof num, "<li class=\"l%d\"><a href=\"#h%d\">", d->b[h].level, h);
        cd_buf_puts(&b, num);
        esc(&b, d->b[h].text);
        cd_buf_puts(&b, "</a></li>\n");
      }
      cd_buf_puts(&b, "</ul></nav>\n");
      break;
    case RB_HEADING:
      snprintf(num, sizeof num, "<h%d id=\"h%d\">", k->level + 1, i);
      cd_buf_puts(&b, num);
      esc(&b, k->text);
      cd_buf_puts(&b, k->level == 1 ? "</h2>\n" : "</h3>\n");
      break;
    case RB_PARA:
      cd_buf_puts(&b, k->warn ? "<p class=\"warn\">" : "<p>");
      esc(&b, k->text);
      cd_buf_puts(&b, "</p>\n");
      break;
    case RB_FIELDS:
      cd_buf_puts(&b, "<table class=\"fields\"><tbody>\n");
      for (int c = 0; c + 1 < k->ncell; c += 2) {
        cd_buf_puts(&b, "<tr><th>");
        esc(&b, k->cell[c]);
        cd_buf_puts(&b, "</th><td>");
        esc(&b, k->cell[c + 1]);
        cd_buf_puts(&b, "</td></tr>\n");
      }
      cd_buf_puts(&b, "</tbody></table>\n");
      break;
    case RB_TABLE: table(&b, k); break;
    case RB_FIGURE:
      snprintf(num, sizeof num, "%d%%", (int)(k->width * 100 + 0.5));
      cd_buf_puts(&b, "<figure style=\"width:");
      cd_buf_puts(&b, num);
      snprintf(num, sizeof num, "\" width=\"%d\" height=\"%d\"", k->pw, k->ph);
      cd_buf_puts(&b, "\"><img alt=\"");
      esc(&b, k->text);
      cd_buf_puts(&b, num);
      cd_buf_puts(&b, " src=\"data:image/png;base64,");
      cd_base64_put(&b, k->png, k->len);
      cd_buf_puts(&b, "\">\n<figcaption>");
      esc(&b, k->text);
      cd_buf_puts(&b, "</figcaption></figure>\n");
      break;
    }
  }
  cd_buf_puts(&b, "<p class=\"sub\" style=\"border:0;border-top:1px solid #b3c2d9;padding-top:.5em;"
                  "font-size:.8em;color:#666\">");
  esc(&b, d->footer);
  cd_buf_puts(&b, " | cranedyn " CD_VERSION ", build ");
  esc(&b, cd_engine_build());
  cd_buf_puts(&b, "</p>\n</main>\n</body>\n</html>\n");
  *out = (unsigned char *)cd_buf_take(&b, len);
  return *out ? 0 : CD_RENDER_EFAIL;
}
