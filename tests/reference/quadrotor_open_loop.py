#!/usr/bin/env python3
"""docs/quadrotor.md's open-loop run, written from ../shared/docs/quadrotor-model.md alone in
plain Python floats (IEEE doubles, no FMA), as a second implementation to compare with
`attitude-rt sim --world quadrotor` column by column.

usage: quadrotor_open_loop.py CMDS.csv RATE_HZ DURATION_S CONFIG.toml OUT.csv

CONFIG.toml's [quadrotor] table is read with the spec's defaults (docs/quadrotor.md's keys).
"""
import math
import sys
import tomllib


def main():
    cmds, rate, duration, config, out = sys.argv[1:6]
    rate, duration = float(rate), float(duration)
    with open(config, "rb") as f:
        q = tomllib.load(f).get("quadrotor", {})
    get = lambda key, default: float(q.get(key, default))
    m, g, l, k, b, i_m = get("m", 0.468), get("g", 9.81), get("l", 0.225), get("k", 2.980e-6), get("b", 1.140e-7), get("i_m", 3.357e-5)
    ixx, iyy, izz = get("ixx", 4.856e-3), get("iyy", 4.856e-3), get("izz", 8.801e-3)
    drag_on = q.get("drag", True)
    ax, ay, az = (get("ax", 0.25), get("ay", 0.25), get("az", 0.25)) if drag_on else (0.0, 0.0, 0.0)
    gyro_on, spinup_on = q.get("gyro", True), q.get("spinup", True)
    tau_m = get("tau_m", 0.02)
    w_min, w_max, n_sub = get("omega_min", 0.0), get("omega_max", 1000.0), int(q.get("substeps", 10))
    spin = [float(v) for v in q.get("spin", [1, -1, 1, -1])]
    layout = q.get("layout", "plus")
    imu_on = q.get("imu", False)
    n_g, k_g, n_a, k_a = get("n_g", 1.7e-4), get("k_g", 2.0e-5), get("n_a", 2.0e-3), get("k_a", 3.0e-3)
    if layout == "plus":
        rx, ry = [l, 0.0, -l, 0.0], [0.0, -l, 0.0, l]
    else:
        a = l * math.sqrt(0.5)
        rx, ry = [a, a, -a, -a], [a, -a, -a, a]
    dt = 1.0 / rate
    n = int(round(duration * rate))
    h = dt / n_sub
    h2, h6 = 0.5 * h, h / 6.0
    with open(cmds) as f:
        lines = [ln for ln in f.read().splitlines() if ln.strip()][1:]
    u = [[float(v) for v in ln.split(",")[1:5]] for ln in lines[:n]]
    phi, theta, psi = [float(v) for v in q.get("attitude", [0, 0, 0])]
    cf, sf = math.cos(phi / 2.0), math.sin(phi / 2.0)
    ct, st = math.cos(theta / 2.0), math.sin(theta / 2.0)
    cp, sp = math.cos(psi / 2.0), math.sin(psi / 2.0)
    q0 = [cf * ct * cp + sf * st * sp, sf * ct * cp - cf * st * sp, cf * st * cp + sf * ct * sp, cf * ct * sp - sf * st * cp]
    if "rotor_speeds" in q:
        w0 = [float(v) for v in q["rotor_speeds"]]
    else:
        w0 = [math.sqrt((m * g) / (4.0 * k))] * 4
    X = ([float(v) for v in q.get("position", [0, 0, 0])] + [float(v) for v in q.get("velocity", [0, 0, 0])] + q0
         + [float(v) for v in q.get("rates", [0, 0, 0])] + w0)
    instant = tau_m == 0.0

    def thrust_torques(om, spin_up):
        T = tx = ty = tz = S = 0.0
        for i in range(4):
            w2 = om[i] * om[i]
            Ti = k * w2
            Qi = b * w2 + i_m * spin_up[i]
            T = T + Ti
            tx = tx + ry[i] * Ti
            ty = ty - rx[i] * Ti
            tz = tz - spin[i] * Qi
            S = S + spin[i] * om[i]
        return T, tx, ty, tz, i_m * S

    def f(X, wc):
        om = X[13:17]
        wd = [0.0] * 4 if instant else [(wc[i] - om[i]) / tau_m for i in range(4)]
        T, tx, ty, tz, hr = thrust_torques(om, wd if spinup_on else [0.0] * 4)
        if not gyro_on:
            hr = 0.0
        qw, qx, qy, qz = X[6:10]
        vx, vy, vz = X[3:6]
        r13 = 2.0 * (qx * qz + qw * qy)
        r23 = 2.0 * (qy * qz - qw * qx)
        r33 = 1.0 - 2.0 * (qx * qx + qy * qy)
        p, q, r = X[10:13]
        return [vx, vy, vz,
                (T * r13 - ax * vx) / m, (T * r23 - ay * vy) / m, (T * r33 - az * vz) / m - g,
                -0.5 * (qx * p + qy * q + qz * r), 0.5 * (qw * p + qy * r - qz * q),
                0.5 * (qw * q + qz * p - qx * r), 0.5 * (qw * r + qx * q - qy * p),
                ((((iyy - izz) * q) * r - hr * q) + tx) / ixx,
                ((((izz - ixx) * p) * r + hr * p) + ty) / iyy,
                ((((ixx - iyy) * p) * q) + tz) / izz] + wd

    mask = (1 << 64) - 1

    def splitmix(s):
        s = (s + 0x9E3779B97F4A7C15) & mask
        z = s
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & mask
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & mask
        return s, z ^ (z >> 31)

    s = int(q.get("imu_seed", 1))
    words = []
    for _ in range(4):
        s, z = splitmix(s)
        words.append(z)

    def rotl(x, r):
        return ((x << r) | (x >> (64 - r))) & mask

    def next_u64():
        res = (rotl((words[1] * 5) & mask, 7) * 9) & mask
        t = (words[1] << 17) & mask
        words[2] ^= words[0]
        words[3] ^= words[1]
        words[1] ^= words[2]
        words[0] ^= words[3]
        words[2] ^= t
        words[3] = rotl(words[3], 45)
        return res

    def normal():
        u1 = 1.0 - (next_u64() >> 11) * 2.0 ** -53
        u2 = (next_u64() >> 11) * 2.0 ** -53
        return math.sqrt(-2.0 * math.log(u1)) * math.cos(6.283185307179586 * u2)

    bg = [float(v) for v in q.get("b_g0", [0, 0, 0])]
    ba = [float(v) for v in q.get("b_a0", [0, 0, 0])]
    sg, sa = n_g * math.sqrt(rate), n_a * math.sqrt(rate)
    kg, ka = k_g * math.sqrt(dt), k_a * math.sqrt(dt)
    with open(out, "w") as o:
        for kk in range(n + 1):
            qw, qx, qy, qz = X[6:10]
            roll = math.atan2(2.0 * (qw * qx + qy * qz), 1.0 - 2.0 * (qx * qx + qy * qy))
            pitch = math.asin(max(-1.0, min(1.0, 2.0 * (qw * qy - qz * qx))))
            yaw = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
            c = [min(max(v, w_min), w_max) for v in u[kk]] if kk < n else [float("nan")] * 4
            row = [kk, kk * dt] + X[0:10] + [roll, pitch, yaw] + X[10:17] + c
            if imu_on:
                nz = [normal() for _ in range(12)]
                T = thrust_torques(X[13:17], [0.0] * 4)[0]
                R = [[1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qw * qz), 2 * (qx * qz + qw * qy)],
                     [2 * (qx * qy + qw * qz), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qw * qx)],
                     [2 * (qx * qz - qw * qy), 2 * (qy * qz + qw * qx), 1 - 2 * (qx * qx + qy * qy)]]
                fw = [(T * R[i][2] - [ax, ay, az][i] * X[3 + i]) / m for i in range(3)]
                fb = [R[0][j] * fw[0] + R[1][j] * fw[1] + R[2][j] * fw[2] for j in range(3)]
                row += [X[10 + i] + bg[i] + sg * nz[i] for i in range(3)]
                row += [fb[i] + ba[i] + sa * nz[3 + i] for i in range(3)]
                for i in range(3):
                    bg[i] += kg * nz[6 + i]
                    ba[i] += ka * nz[9 + i]
            o.write(",".join(repr(v) for v in row) + "\n")
            if kk == n:
                break
            wc = c
            if instant:
                X[13:17] = wc
            for _ in range(n_sub):
                k1 = f(X, wc)
                k2 = f([X[i] + h2 * k1[i] for i in range(17)], wc)
                k3 = f([X[i] + h2 * k2[i] for i in range(17)], wc)
                k4 = f([X[i] + h * k3[i] for i in range(17)], wc)
                X = [X[i] + h6 * (((k1[i] + 2.0 * k2[i]) + 2.0 * k3[i]) + k4[i]) for i in range(17)]
                nq = math.sqrt(X[6] * X[6] + X[7] * X[7] + X[8] * X[8] + X[9] * X[9])
                for i in range(6, 10):
                    X[i] = X[i] / nq


if __name__ == "__main__":
    main()
