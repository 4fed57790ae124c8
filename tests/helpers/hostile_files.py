"""Trajectory files that the readers must refuse (with the message each names) or read through stops."""


def rows_text(times, x):
    return "".join(f"{t!r},{x(t)!r},0\n" for t in times).encode()


# (file, what the message says, trajectory.fit_time_scale); the fit's refusals mirror tests/test_trajectories.py
HOSTILE_CSV = {
    "binary": (b"t,x,y\n0,0,0\n\x00\x01\x02\xff\xfe\n", ":3: NUL byte", 2.0),
    "non-monotone": (b"t,x,y\n0,0,0\n1,1,0\n0.5,2,0\n2,3,0\n3,4,0\n", "time must increase strictly", 2.0),
    "nan": (b"t,x,y\n0,0,0\n1,nan,0\n2,2,0\n3,3,0\n", ":3: expected a finite number in column 2 (x), got 'nan'", 2.0),
    "long line": (b"t,x,y\n0,0,0\n" + b"1" * 100000 + b",0,0\n", ":3: line longer", 2.0),
    "text": (b"t,x,y\n0,0,0\nhello,world,!\n", ":3: expected a finite number in column 1 (t), got 'hello'", 2.0),
    "short row": (b"y,t,x\n0,0,0\n1,1\n", ":3: the row ends before column 3 (x)", 2.0),
    "header names none": (b"# from a logger\na,b,c\n0,0,0\n", ":2: the header 'a,b,c' does not name t (or time), x or y",
                          2.0),
    "header without y": (b"Time [s],X [m],z\n0,0,0\n", ":1: the header 'Time [s],X [m],z' does not name y", 2.0),
    "header names t twice": (b"t,x,y,time\n0,0,0,0\n", "names t twice (columns 1 and 4)", 2.0),
    "header in mm": (b'"t","x (mm)","y (mm)"\n0,0,0\n', "gives x in 'mm' (column 2)", 2.0),
    "long header": (b"t," + b"w" * 120 + b",x\n0,0,0\n", ":1: the header 't," + "w" * 78 + "...' does not name y", 2.0),
    "too short": (b"0,0,0\n1,1,0\n", "at least 4 samples", 2.0),
    "too few for the fit": (rows_text([k / 10 for k in range(31)], lambda t: t), "31 samples cannot determine a spline "
                            "of 35 coefficients (time scale 0.1 s over 3.0 s)", 0.1),
    "gap": (rows_text([k / 10 for k in [*range(40), *range(120, 160)]], lambda t: t),
            "the knot interval [3.975, 4.96875] s holds no sample", 1.0),  # 16 intervals of 15.9/16 s
    # 3 s / 1e-310 s is inf intervals: the library's round() raises OverflowError, the C fit refuses it
    "tiny time scale": (rows_text([k / 10 for k in range(31)], lambda t: t), "31 samples cannot determine", 1e-310),
    # t_end - t_start overflows to inf: the library's round() raises OverflowError again
    "span beyond the largest double": (b"-1e308,0,0\n-1e300,1,0\n1e300,2,0\n1e308,3,0\n",
                                       "4 samples cannot determine a spline of inf coefficients (time scale 2.0 s "
                                       "over inf s)", 2.0),
    "four samples for seven coefficients": (b"0,0,0\n1,1,0\n2,2,0\n3,3,0\n", "4 samples cannot determine a spline of 7",
                                            2.0),
    "too few between stops": (rows_text([k / 10 for k in range(61)], lambda t: min(max(t - 1.0, 0.0), 1.0)),
                              "(the part from 1 s to 2 s between stops): 11 samples cannot determine a spline of 19", 0.05),
    "standing still": (b"".join(b"%g,1.0,2.0\n" % (0.1 * k) for k in range(201)),
                       "the fitted trajectory never moves (its speed stays below 0.01 m/s)", 2.0),
}


STOPPING = {  # (file text, trajectory.fit_time_scale, trajectory.stop_radius)
    "halts": (rows_text([k / 10 for k in range(101)], lambda t: min(t, 5.0)), 1.0, 0.001),
    # rest, 2 m at 0.5 m/s, a 1 s stop, back the same way (it turns half round on the spot), rest
    "there and back": (rows_text([k / 20 for k in range(241)], lambda t: min(max(0.5 * (t - 1.0), 0.0), 2.0)
                                  - min(max(0.5 * (t - 7.0), 0.0), 2.0)), 0.7, 0.001),
    # 0.4 m out at 0.1 m/s and back without a stop: below 1 cm/s the fit creeps backwards against its
    # held heading, where the reference stands
    "turns back": (rows_text([k / 20 for k in range(241)], lambda t: 0.4 - abs(0.4 - min(max(0.1 * (t - 1.0), 0.0),
                                                                                      0.8))), 0.7, 0.001),
    # the shipped example with 1 mm of noise, its stops found with a 5 mm radius
    "noisy example": (None, 1.0, 0.005),
}


