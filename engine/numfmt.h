/* The shortest decimal text of a double that reads back to the same bits. */
#ifndef CD_NUMFMT_H
#define CD_NUMFMT_H

#include <stddef.h>

/* Longest text cd_fmt_double writes, without a NUL. */
#define CD_FMT_MAX 26

/* Writes finite x as the shortest decimal that strtod reads back as x (the
 * nearest to x of those, ties to even): "0.03", "12.25", "-0", "1e23",
 * "5e-324"; fixed notation for decimal exponents -5..16, d.ddde-7 outside.
 * Writes no NUL; returns the length. x must be finite. */
int cd_fmt_double(char *out, double x);

#endif
