/* Python's float operations that CPython computes itself rather than by the libm call of the same name
   (pyfloat.c): the C twins of controller/ call these where their Python twins call the builtins. */
#ifndef PYFLOAT_H
#define PYFLOAT_H

double py_min(double a, double b);   /* min(a, b) */
double py_max(double a, double b);   /* max(a, b) */
double py_mod(double a, double b);   /* a % b: the sign of the divisor */
double py_hypot(double x, double y); /* math.hypot(x, y) of CPython 3.11: correctly rounded, as libm's is not */

#endif
