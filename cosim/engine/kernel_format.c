/* Rows of doubles as CSV text, each number exactly as C's and Python's "%.17g" write it.

   results.csv holds 17 significant digits, so that a file read back reproduces the run bit
   for bit (cosim/records/csv_file.py). Python's format() and glibc's printf both take about
   1 us per number for that, more than the whole co-simulation step of the native FMUs; this
   takes a tenth of it. The digits are exact: for 1e-6 <= |x| < 1e17 the number x = m 2^e
   times 10^p (p = 16 - floor(log10 |x|) <= 22) is an integer of at most 128 bits, which is
   shifted by -e and rounded half to even like a correctly rounded printf; every other number
   goes to snprintf. tests/test_kernel.py checks it against Python's format on random bit
   patterns over the whole range of doubles. C99, no globals. */

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#define DIGITS 17
#define MAX_POWER 22          /* 2^53 * 10^22 < 2^127 */
#define NUMBER_CHARS 25       /* "-1.2345678901234567e-308" and a separator */

/* a 128-bit unsigned integer as four 32-bit limbs, least significant first */
typedef struct { uint64_t limb[4]; } U128;

static void times_ten(U128 *x)
{
    uint64_t carry = 0;
    for (int i = 0; i < 4; i++) {
        uint64_t v = x->limb[i] * 10u + carry;
        x->limb[i] = v & 0xffffffffu;
        carry = v >> 32;
    }
}

/* x as two 64-bit halves */
static void halves(const U128 *x, uint64_t *high, uint64_t *low)
{
    *high = (x->limb[3] << 32) | x->limb[2];
    *low = (x->limb[1] << 32) | x->limb[0];
}

/* bits 0 .. s - 1 of x (1 <= s < 128) are not all zero */
static int low_bits_set(uint64_t high, uint64_t low, int s)
{
    if (s <= 64) return (s == 64 ? low : low & ((UINT64_C(1) << s) - 1u)) != 0;
    return low != 0 || (high & ((UINT64_C(1) << (s - 64)) - 1u)) != 0;
}

/* x >> s (0 <= s < 128) as a 64-bit integer (the caller knows it fits) */
static uint64_t shifted(uint64_t high, uint64_t low, int s)
{
    if (s == 0) return low;
    if (s < 64) return (low >> s) | (high << (64 - s));
    return high >> (s - 64);
}

/* the 17 significant digits of a > 0 as an integer in [10^16, 10^17) and the decimal exponent
   of the first digit; 0 if a is outside the exact range */
static int exact_digits(double a, uint64_t *digits, int *exponent)
{
    if (!(a >= 1e-6 && a < 1e17)) return 0;
    int e2;
    double f = frexp(a, &e2);                 /* a = f 2^e2, 0.5 <= f < 1 */
    uint64_t m = (uint64_t)ldexp(f, 53);      /* exact: a = m 2^(e2 - 53) */
    int shift = 53 - e2;                      /* a = m / 2^shift; shift >= -4 for a < 1e17 */
    int x = (int)floor(log10(a));             /* a guess, corrected below */
    for (int attempt = 0; attempt < 3; attempt++) {
        int p = DIGITS - 1 - x;
        if (p < 0 || p > MAX_POWER) return 0;
        U128 n = {{m & 0xffffffffu, m >> 32, 0, 0}};
        for (int i = 0; i < p; i++) times_ten(&n);
        uint64_t high, low, d;
        halves(&n, &high, &low);
        if (shift <= 0) {
            d = low << -shift;                     /* an integer times 2^-shift: no rounding */
        } else {
            d = shifted(high, low, shift);
            int half = (int)(shifted(high, low, shift - 1) & 1u);
            int rest = shift > 1 && low_bits_set(high, low, shift - 1);
            if (half && (rest || (d & 1u))) d++;   /* round half to even */
        }
        if (d >= 100000000000000000u) x++;         /* rounded up to 10^17, or the guess was low */
        else if (d < 10000000000000000u) x--;      /* the guess was high */
        else {
            *digits = d;
            *exponent = x;
            return 1;
        }
    }
    return 0;
}

/* x as "%.17g" into out (NUMBER_CHARS bytes at least); the length */
static size_t format_number(double x, char *out)
{
    uint64_t d;
    int e;
    if (x == 0.0) {
        memcpy(out, signbit(x) ? "-0" : "0", 3);
        return strlen(out);
    }
    if (isnan(x)) {  /* as Python writes it (glibc would write -nan for a negative one) */
        memcpy(out, "nan", 4);
        return 3;
    }
    if (!exact_digits(fabs(x), &d, &e)) return (size_t)snprintf(out, NUMBER_CHARS, "%.17g", x);
    char digits[DIGITS];
    for (int i = DIGITS - 1; i >= 0; i--, d /= 10) digits[i] = (char)('0' + d % 10);
    int used = DIGITS;
    while (used > 1 && digits[used - 1] == '0') used--;   /* %g drops trailing zeros */
    size_t n = 0;
    if (signbit(x)) out[n++] = '-';
    if (e < -4 || e >= DIGITS) {
        out[n++] = digits[0];
        if (used > 1) {
            out[n++] = '.';
            memcpy(out + n, digits + 1, (size_t)used - 1);
            n += (size_t)used - 1;
        }
        n += (size_t)snprintf(out + n, 6, "e%c%02d", e < 0 ? '-' : '+', e < 0 ? -e : e);
    } else if (e >= 0) {
        memcpy(out + n, digits, (size_t)e + 1);
        n += (size_t)e + 1;
        if (used > e + 1) {
            out[n++] = '.';
            memcpy(out + n, digits + e + 1, (size_t)(used - e - 1));
            n += (size_t)(used - e - 1);
        }
    } else {
        out[n++] = '0';
        out[n++] = '.';
        for (int i = 0; i < -e - 1; i++) out[n++] = '0';
        memcpy(out + n, digits, (size_t)used);
        n += (size_t)used;
    }
    out[n] = '\0';
    return n;
}

/* n_rows rows of width doubles as CSV lines (comma-separated, each ending in a newline) into
   out of capacity bytes; the number of bytes written, or 0 if capacity is below
   kernel_format_capacity(n_rows, width) */
size_t kernel_format_capacity(size_t n_rows, size_t width) { return n_rows * width * NUMBER_CHARS + 1; }

size_t kernel_format_rows(const double *rows, size_t n_rows, size_t width, char *out, size_t capacity)
{
    if (capacity < kernel_format_capacity(n_rows, width)) return 0;
    size_t n = 0;
    for (size_t r = 0; r < n_rows; r++) {
        for (size_t i = 0; i < width; i++) {
            n += format_number(rows[r * width + i], out + n);
            out[n++] = i + 1 < width ? ',' : '\n';
        }
    }
    out[n] = '\0';
    return n;
}
