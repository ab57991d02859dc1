/**
 * The rotation that best maps a set of source directions onto target directions
 * (Wahba's problem), solved with Horn's quaternion method:
 * B. K. P. Horn, "Closed-form solution of absolute orientation using unit quaternions",
 * JOSA A 4(4), 1987, section 4. Used for bones with several children (pelvis, spine3),
 * where no single shortest-arc rotation can aim at every child.
 */
import { Quaternion, Vector3 } from 'three';

/** Largest off-diagonal magnitude at which the Jacobi sweeps stop (relative to the diagonal). */
const JACOBI_TOLERANCE = 1e-14;
/** Cyclic Jacobi on a 4x4 converges quadratically; 30 sweeps is far more than it needs. */
const JACOBI_MAX_SWEEPS = 30;

/**
 * Rotation q minimising sum_i w_i |t_i - q r_i|^2, written into `out`.
 * Directions need not be unit length; scale them to weight them. At least two
 * non-parallel pairs make the answer unique.
 */
export function bestFitRotation(
  sources: readonly Vector3[],
  targets: readonly Vector3[],
  out: Quaternion = new Quaternion(),
): Quaternion {
  if (sources.length !== targets.length || sources.length === 0) {
    throw new Error(`bestFitRotation: need matching non-empty lists, got ${sources.length} and ${targets.length}`);
  }
  // 1. Correlation S_ab = sum_i r_a t_b (Horn eq. 36).
  let sxx = 0, sxy = 0, sxz = 0, syx = 0, syy = 0, syz = 0, szx = 0, szy = 0, szz = 0;
  for (let i = 0; i < sources.length; i++) {
    const r = sources[i];
    const t = targets[i];
    sxx += r.x * t.x; sxy += r.x * t.y; sxz += r.x * t.z;
    syx += r.y * t.x; syy += r.y * t.y; syz += r.y * t.z;
    szx += r.z * t.x; szy += r.z * t.y; szz += r.z * t.z;
  }
  // 2. Horn's symmetric 4x4 N (eq. 39) over quaternion components (w, x, y, z).
  const n = [
    [sxx + syy + szz, syz - szy, szx - sxz, sxy - syx],
    [syz - szy, sxx - syy - szz, sxy + syx, szx + sxz],
    [szx - sxz, sxy + syx, -sxx + syy - szz, syz + szy],
    [sxy - syx, szx + sxz, syz + szy, -sxx - syy + szz],
  ];
  // 3. The eigenvector of the largest eigenvalue is the optimal rotation.
  const { values, vectors } = symmetricEigen4(n);
  let best = 0;
  for (let k = 1; k < 4; k++) if (values[k] > values[best]) best = k;
  out.set(vectors[1][best], vectors[2][best], vectors[3][best], vectors[0][best]);
  return out.normalize();
}

/** Eigen-decomposition of a symmetric 4x4 by cyclic Jacobi rotations; columns of `vectors` are eigenvectors. */
export function symmetricEigen4(matrix: readonly (readonly number[])[]): { values: number[]; vectors: number[][] } {
  const a = matrix.map((row) => [...row]);
  const v = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]];
  for (let sweep = 0; sweep < JACOBI_MAX_SWEEPS; sweep++) {
    let off = 0;
    let diag = 0;
    for (let p = 0; p < 4; p++) {
      diag += Math.abs(a[p][p]);
      for (let q = p + 1; q < 4; q++) off += Math.abs(a[p][q]);
    }
    if (off <= JACOBI_TOLERANCE * Math.max(diag, Number.MIN_VALUE)) break;
    for (let p = 0; p < 3; p++) {
      for (let q = p + 1; q < 4; q++) {
        if (a[p][q] === 0) continue;
        // Rotation angle that zeroes a[p][q] (Golub & Van Loan, Algorithm 8.4.1).
        const theta = (a[q][q] - a[p][p]) / (2 * a[p][q]);
        const t = Math.sign(theta || 1) / (Math.abs(theta) + Math.sqrt(theta * theta + 1));
        const c = 1 / Math.sqrt(t * t + 1);
        const s = t * c;
        for (let k = 0; k < 4; k++) {
          const akp = a[k][p];
          const akq = a[k][q];
          a[k][p] = c * akp - s * akq;
          a[k][q] = s * akp + c * akq;
        }
        for (let k = 0; k < 4; k++) {
          const apk = a[p][k];
          const aqk = a[q][k];
          a[p][k] = c * apk - s * aqk;
          a[q][k] = s * apk + c * aqk;
        }
        for (let k = 0; k < 4; k++) {
          const vkp = v[k][p];
          const vkq = v[k][q];
          v[k][p] = c * vkp - s * vkq;
          v[k][q] = s * vkp + c * vkq;
        }
      }
    }
  }
  return { values: [a[0][0], a[1][1], a[2][2], a[3][3]], vectors: v };
}
