/* Rows of doubles as CSV text, each number exactly as C's and Python's "%.17g" write it.

   results.csv holds 17 significant digits, so that a file read back reproduces the run bit
   for bit (cosim/records/csv_file.py). Python's format() and glibc's printf both take about
   1 us per number for that, more than the whole co-simulation step of the native FMUs; this
   takes a fraction of it. The digits are exact: the number x = m 2^-s (m the 53-bit
   significand) times 10^p (p = 16 - floor(log10 |x|)) is an integer, which is shifted by s and
   rounded half to even like a correctly rounded printf. For 1e-22 < |x| < 2^52 (every number
   of a co-simulation but the tiny ones) 10^p < 2^128 and the product fits in three 64-bit
   words (fast_digits); otherwise, for |x| < 1e17, it is a big integer of at most 1216 bits
   (the smallest subnormal's); larger numbers, rare in a co-simulation, go to snprintf.
   tests/cosim/test_kernel.py checks it against Python's format on random bit patterns over the whole
   range of doubles and on the ties of half to even. C99, no globals. */

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#define DIGITS 17
#define LIMBS 38              /* 1216 bits: 2^53 10^340, the smallest subnormal's digits */
#define NUMBER_CHARS 25       /* "-1.2345678901234567e-308" and a separator */

/* an unsigned integer in 32-bit limbs (kept in 64-bit words), least significant first */
typedef struct { uint64_t limb[LIMBS]; int used; } Big;

/* x *= f for f < 2^32 */
static void multiply(Big *x, uint64_t f)
{
    uint64_t carry = 0;
    for (int i = 0; i < x->used; i++) {
        uint64_t v = x->limb[i] * f + carry;
        x->limb[i] = v & 0xffffffffu;
        carry = v >> 32;
    }
    if (carry && x->used < LIMBS) x->limb[x->used++] = carry;
}

static uint64_t limb(const Big *x, int i) { return i < x->used ? x->limb[i] : 0u; }

/* bits s .. s + 63 of x */
static uint64_t bits_from(const Big *x, int s)
{
    int i = s / 32, r = s % 32;
    uint64_t v = (limb(x, i + 1) << 32) | limb(x, i);
    return r == 0 ? v : (v >> r) | (limb(x, i + 2) << (64 - r));
}

/* bits 0 .. s - 1 of x are not all zero */
static int low_bits_set(const Big *x, int s)
{
    for (int i = 0; i < s / 32; i++)
        if (limb(x, i)) return 1;
    return s % 32 != 0 && (limb(x, s / 32) & ((UINT64_C(1) << (s % 32)) - 1u)) != 0;
}

/* 10^0 .. 10^19, the powers of ten below 2^64 */
static const uint64_t POWERS_OF_TEN[20] = {
    UINT64_C(1), UINT64_C(10), UINT64_C(100), UINT64_C(1000), UINT64_C(10000), UINT64_C(100000),
    UINT64_C(1000000), UINT64_C(10000000), UINT64_C(100000000), UINT64_C(1000000000), UINT64_C(10000000000),
    UINT64_C(100000000000), UINT64_C(1000000000000), UINT64_C(10000000000000), UINT64_C(100000000000000),
    UINT64_C(1000000000000000), UINT64_C(10000000000000000), UINT64_C(100000000000000000),
    UINT64_C(1000000000000000000), UINT64_C(10000000000000000000)};

/* the 128-bit product a b as high and low words */
static inline void multiply_64(uint64_t a, uint64_t b, uint64_t *high, uint64_t *low)
{
    uint64_t a0 = a & 0xffffffffu, a1 = a >> 32, b0 = b & 0xffffffffu, b1 = b >> 32;
    uint64_t p00 = a0 * b0, p01 = a0 * b1, p10 = a1 * b0, p11 = a1 * b1;
    uint64_t middle = (p00 >> 32) + (p01 & 0xffffffffu) + (p10 & 0xffffffffu);
    *low = (middle << 32) | (p00 & 0xffffffffu);
    *high = p11 + (p01 >> 32) + (p10 >> 32) + (middle >> 32);
}

/* bit i of the 192-bit integer w (least significant word first) */
static unsigned bit_of(const uint64_t w[3], int i) { return (unsigned)(w[i / 64] >> (i % 64)) & 1u; }

/* exact_digits for a = m / 2^shift, 2^e2 <= a < 2^(e2 + 1), when 1 <= shift and 10^p < 2^128
   (p = 16 - g, g = floor(e2 log10 2), so that floor(a 10^p) is in [10^16, 10^18)): the product
   m 10^p in three words, shifted right by shift; 0 where it does not apply (the caller takes
   the big integers then) */
static int fast_digits(uint64_t m, int shift, int e2, uint64_t *digits, int *exponent)
{
    /* floor(e2 log10 2) by 78913 / 2^18 (right for |e2| < 1650): the decimal exponent is g or g + 1 */
    int g = e2 >= 0 ? (e2 * 78913) >> 18 : -((-e2 * 78913 + (1 << 18) - 1) >> 18);
    int p = DIGITS - 1 - g;
    if (p < 0 || p > 38 || shift < 1 || shift > 127) return 0;
    uint64_t ten_high = 0, ten_low;                            /* 10^p, 128 bits */
    if (p <= 19)
        ten_low = POWERS_OF_TEN[p];
    else
        multiply_64(POWERS_OF_TEN[19], POWERS_OF_TEN[p - 19], &ten_high, &ten_low);
    uint64_t w[4], high_low, high_high;                        /* w = m 10^p < 2^181; w[3] = 0 */
    multiply_64(m, ten_low, &w[1], &w[0]);
    multiply_64(m, ten_high, &high_high, &high_low);
    w[1] += high_low;
    w[2] = high_high + (w[1] < high_low);
    w[3] = 0;
    int word = shift / 64, r = shift % 64;
    uint64_t d = r == 0 ? w[word] : (w[word] >> r) | (w[word + 1] << (64 - r));  /* floor(a 10^p) < 2^61 */
    unsigned half = bit_of(w, shift - 1);                      /* the first bit below the point */
    int below = 0;                                             /* any bit after it */
    for (int i = 0; i < (shift - 1) / 64; i++) below |= w[i] != 0;
    below |= ((shift - 1) % 64 != 0 && (w[(shift - 1) / 64] & ((UINT64_C(1) << ((shift - 1) % 64)) - 1u)) != 0);
    if (d < POWERS_OF_TEN[16] || d >= POWERS_OF_TEN[18]) return 0;
    if (d < POWERS_OF_TEN[17]) {
        d += half && (below || d & 1u);                        /* round half to even */
        *exponent = g;
    } else {                                                   /* one digit too many: drop it, rounding */
        uint64_t last = d % 10u;
        d /= 10u;
        d += last > 5u || (last == 5u && (half || below || d & 1u));
        *exponent = g + 1;
    }
    if (d == POWERS_OF_TEN[17]) {                              /* 99...9.5 rounded up: one digit more */
        d /= 10u;
        ++*exponent;
    }
    *digits = d;
    return 1;
}

/* the 17 significant digits of a > 0 as an integer in [10^16, 10^17) and the decimal exponent
   of the first digit; 0 if a >= 1e17 (left to snprintf) */
static int exact_digits(double a, uint64_t *digits, int *exponent)
{
    if (!(a < 1e17)) return 0;
    uint64_t bits;
    memcpy(&bits, &a, sizeof bits);
    int biased = (int)(bits >> 52);
    uint64_t m = bits & ((UINT64_C(1) << 52) - 1u);
    int shift = 1074;                          /* a subnormal: a = m / 2^1074 */
    if (biased > 0) {
        m |= UINT64_C(1) << 52;
        shift = 1075 - biased;                 /* a = m / 2^shift; shift >= -4 for a < 1e17 */
        if (fast_digits(m, shift, biased - 1023, digits, exponent)) return 1;
    }
    int x = (int)floor(log10(a));             /* a guess, corrected below */
    for (int attempt = 0; attempt < 3; attempt++) {
        int p = DIGITS - 1 - x;
        if (p < 0 || 53 + 3.33 * p >= 32.0 * LIMBS - 64) return 0;
        Big n;                                 /* limbs at and above n.used are never read */
        n.limb[0] = m & 0xffffffffu;
        n.limb[1] = m >> 32;
        n.used = 2;
        int left = p;
        for (; left >= 9; left -= 9) multiply(&n, 1000000000u);
        uint64_t rest = 1;
        for (; left > 0; left--) rest *= 10u;
        if (rest > 1) multiply(&n, rest);
        uint64_t d = shift <= 0 ? bits_from(&n, 0) << -shift : bits_from(&n, shift);   /* floor(a 10^p) */
        if (d < UINT64_C(10000000000000000)) {            /* the guess was high */
            x--;
            continue;
        }
        if (d >= UINT64_C(100000000000000000)) {          /* the guess was low */
            x++;
            continue;
        }
        if (shift > 0 && (bits_from(&n, shift - 1) & 1u) && (d & 1u || low_bits_set(&n, shift - 1)))
            d++;                                          /* round half to even */
        if (d == UINT64_C(100000000000000000)) {          /* 99...9.5 rounded up: one digit more */
            d /= 10;
            x++;
        }
        *digits = d;
        *exponent = x;
        return 1;
    }
    return 0;
}

/* "00" "01" .. "99": two digits at a time */
static const char PAIRS[] =
    "0001020304050607080910111213141516171819202122232425262728293031323334353637383940414243444546474849"
    "5051525354555657585960616263646566676869707172737475767778798081828384858687888990919293949596979899";

/* the four digits of v < 10^4 into out */
static void four_digits(char *out, uint32_t v)
{
    uint32_t high = v / 100u;
    memcpy(out, PAIRS + 2 * high, 2);
    memcpy(out + 2, PAIRS + 2 * (v - 100u * high), 2);
}

/* x as "%.17g" into out (NUMBER_CHARS bytes at least); the length */
static size_t format_number(double x, char *out)
{
    uint64_t d;
    int e;
    if (x == 0.0) {
        const char *zero = signbit(x) ? "-0" : "0";
        memcpy(out, zero, strlen(zero) + 1);
        return strlen(zero);
    }
    if (isnan(x)) {  /* as Python writes it (glibc would write -nan for a negative one) */
        memcpy(out, "nan", 4);
        return 3;
    }
    if (isinf(x) || !exact_digits(fabs(x), &d, &e)) return (size_t)snprintf(out, NUMBER_CHARS, "%.17g", x);
    char digits[DIGITS];
    uint32_t high = (uint32_t)(d / 100000000u), low = (uint32_t)(d % 100000000u);   /* 32-bit divisions */
    four_digits(digits + 13, low % 10000u);
    four_digits(digits + 9, low / 10000u);
    four_digits(digits + 5, high % 10000u);
    high /= 10000u;                                                                  /* < 10^5 */
    four_digits(digits + 1, high % 10000u);
    digits[0] = (char)('0' + high / 10000u);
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
        int magnitude = e < 0 ? -e : e;   /* at least two digits, as printf writes it */
        out[n++] = 'e';
        out[n++] = e < 0 ? '-' : '+';
        if (magnitude >= 100) out[n++] = (char)('0' + magnitude / 100);
        out[n++] = (char)('0' + magnitude / 10 % 10);
        out[n++] = (char)('0' + magnitude % 10);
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
