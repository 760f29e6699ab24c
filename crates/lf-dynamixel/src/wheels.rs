//! Wheel mode: the four wheel speeds of eq. (14) (rad/s) as AX-12W Moving Speed registers and
//! one SYNC WRITE for the robot.
//!
//! In wheel mode Moving Speed is an output ratio, not a closed-loop speed, so the mapping is a
//! model: by default linear, `ratio = mount · scale · ω / ω_no_load` with `ω_no_load` the
//! AX-12W's no-load speed (`lf_core::AX12W_NO_LOAD_SPEED`, 470 rev/min at 12 V) and `scale`
//! a per-wheel calibration (1 by default; measure it on the robot: a loaded wheel turns slower
//! than the no-load speed at the same ratio). The register is `round(|ratio| · 1023)`, at most
//! 1023, with bit 10 set for a negative ratio (clockwise).
//!
//! Eq. (14)'s rows, with `v_x` to the robot's right and `v_y` forward, put the wheels in the
//! order front-left, front-right, rear-left, rear-right: for `ω > 0` wheels 2 and 4 (right)
//! roll forward and 1 and 3 (left) backward, for `v_x > 0` wheels 1 and 4 roll forward. A
//! positive wheel speed rolls its wheel forward. The left servos are mounted mirrored, so to
//! roll forward they turn the other way: [`WheelServos::paper`] marks wheels 1 and 3
//! [`Mount::Mirrored`].

use crate::ax12w::{CW_ANGLE_LIMIT, CW_BIT, MOVING_SPEED, SPEED_STEPS, TORQUE_ENABLE};
use crate::packet::{Error, MAX_ID, sync_write};
use lf_core::Real;

/// How a servo is mounted: whether a positive wheel speed is counter-clockwise (`Direct`) or
/// clockwise (`Mirrored`) on the servo's register.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mount {
    /// Rolling forward is counter-clockwise, Moving Speed 0 … 1023.
    Direct,
    /// Rolling forward is clockwise, Moving Speed 1024 … 2047.
    Mirrored,
}

/// The registers of one sample and what rounding cost.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WheelCommand<T> {
    /// Moving Speed of each wheel, in the order of eq. (14).
    pub registers: [u16; 4],
    /// The speed each register stands for under the model, rad/s.
    pub commanded: [T; 4],
    /// Wanted minus commanded speed, rad/s: the quantization error (at most half a step,
    /// `ω_no_load / 2046 / scale`, about 0.024 rad/s), or more where the ratio was clamped.
    pub quantization_error: [T; 4],
}

/// The four servos of one robot: IDs in the order of eq. (14), mounts, calibration scales and
/// the speed at full output.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WheelServos<T> {
    ids: [u8; 4],
    /// `mount · scale · 1023 / ω_no_load`: register steps per rad/s, signed.
    steps_per_rad_s: [T; 4],
}

/// A whole, non-negative number of steps ≤ 1023 as an integer (through `f64`: exact).
#[inline]
fn to_u16<T: Real>(steps: T) -> u16 {
    nalgebra::try_convert::<T, f64>(steps).map_or(0, |v| v as u16)
}

/// Bytes of one robot's SYNC WRITE of Moving Speed: 8 + 4 · (1 + 2).
pub const WHEEL_PACKET_LEN: usize = 20;

impl<T: Real> WheelServos<T> {
    /// Validated servos: IDs 0 … 253 and distinct, scales and `no_load_speed` (rad/s) finite
    /// and positive.
    pub fn new(
        ids: [u8; 4],
        mounts: [Mount; 4],
        scales: [T; 4],
        no_load_speed: T,
    ) -> Result<Self, Error> {
        for (i, id) in ids.iter().enumerate() {
            if *id > MAX_ID {
                return Err(Error::InvalidId(*id));
            }
            if ids.iter().skip(i + 1).any(|other| other == id) {
                return Err(Error::BadConfiguration("two wheels share a servo ID"));
            }
        }
        let good = |x: T| x.is_finite() && x > T::zero();
        if !scales.iter().all(|s| good(*s)) {
            return Err(Error::BadConfiguration(
                "a calibration scale is not positive",
            ));
        }
        if !good(no_load_speed) {
            return Err(Error::BadConfiguration("the no-load speed is not positive"));
        }
        let full: T = nalgebra::convert(f64::from(SPEED_STEPS));
        let mut steps_per_rad_s = [T::zero(); 4];
        for ((k, m), s) in steps_per_rad_s.iter_mut().zip(mounts).zip(scales) {
            let sign = if m == Mount::Direct {
                T::one()
            } else {
                -T::one()
            };
            *k = sign * s * full / no_load_speed;
        }
        Ok(Self {
            ids,
            steps_per_rad_s,
        })
    }

    /// The paper's robot: IDs 1, 2, 3, 4 in the order of eq. (14), the left wheels (1, 3)
    /// mirrored, no calibration, the AX-12W's no-load speed.
    pub fn paper() -> Self {
        let mirrored = [
            Mount::Mirrored,
            Mount::Direct,
            Mount::Mirrored,
            Mount::Direct,
        ];
        let no_load = nalgebra::convert(lf_core::AX12W_NO_LOAD_SPEED);
        // The paper's IDs, mounts and speed are valid; the fallback is never taken.
        Self::new([1, 2, 3, 4], mirrored, [T::one(); 4], no_load).unwrap_or(Self {
            ids: [1, 2, 3, 4],
            steps_per_rad_s: [T::one(); 4],
        })
    }

    /// The servo IDs.
    pub fn ids(&self) -> [u8; 4] {
        self.ids
    }

    /// The Moving Speed registers for four wheel speeds (rad/s, eq. (14) order): the control
    /// path's call, a multiply, a rounding and a clamp a wheel.
    #[inline]
    pub fn registers(&self, wheel_speeds: &[T; 4]) -> Result<[u16; 4], Error> {
        let full: T = nalgebra::convert(f64::from(SPEED_STEPS));
        let half: T = nalgebra::convert(0.5);
        let mut out = [0u16; 4];
        for ((slot, &w), &steps_per_rad_s) in
            out.iter_mut().zip(wheel_speeds).zip(&self.steps_per_rad_s)
        {
            if !w.is_finite() {
                return Err(Error::NonFinite);
            }
            let ratio = w * steps_per_rad_s;
            // Round half away from zero, then clamp: |register| ≤ 1023 whatever the speed.
            let steps = (ratio.abs() + half).floor().min(full);
            *slot = to_u16(steps) | if ratio < T::zero() { CW_BIT } else { 0 };
        }
        Ok(out)
    }

    /// The wheel speed (rad/s) a Moving Speed register of wheel `wheel` (0 … 3, eq. (14)
    /// order) stands for under the model: what an emulated servo turns at. Bit 10 is the
    /// direction; bits above it are ignored, as the servo does.
    pub fn speed(&self, wheel: usize, register: u16) -> T {
        let Some(&k) = self.steps_per_rad_s.get(wheel) else {
            return T::zero();
        };
        let steps: T = nalgebra::convert(f64::from(register & SPEED_STEPS));
        let signed = if register & CW_BIT != 0 {
            -steps
        } else {
            steps
        };
        signed / k
    }

    /// The registers with what they stand for: the speed each commands under the model and
    /// the quantization error (for reports and tests; the control path needs
    /// [`WheelServos::registers`] only).
    pub fn command(&self, wheel_speeds: &[T; 4]) -> Result<WheelCommand<T>, Error> {
        let registers = self.registers(wheel_speeds)?;
        let mut out = WheelCommand {
            registers,
            commanded: [T::zero(); 4],
            quantization_error: [T::zero(); 4],
        };
        for (i, ((c, e), &w)) in out
            .commanded
            .iter_mut()
            .zip(out.quantization_error.iter_mut())
            .zip(wheel_speeds)
            .enumerate()
        {
            *c = self.speed(i, registers.get(i).copied().unwrap_or(0));
            *e = w - *c;
        }
        Ok(out)
    }

    /// One SYNC WRITE of Moving Speed to all four servos into `out` (20 bytes), with the
    /// registers it carries.
    pub fn sync_write(
        &self,
        wheel_speeds: &[T; 4],
        out: &mut [u8],
    ) -> Result<(usize, [u16; 4]), Error> {
        let registers = self.registers(wheel_speeds)?;
        let mut entries = [0u8; 12];
        for (chunk, (id, r)) in entries
            .chunks_exact_mut(3)
            .zip(self.ids.iter().zip(registers))
        {
            let [lo, hi] = r.to_le_bytes();
            chunk.copy_from_slice(&[*id, lo, hi]);
        }
        let n = sync_write(out, MOVING_SPEED, 2, &entries)?;
        Ok((n, registers))
    }

    /// The setup packets into `out`, back to back: wheel mode (CW and CCW Angle Limit 0, one
    /// SYNC WRITE of 4 bytes a servo from address 6) then torque on (SYNC WRITE of Torque
    /// Enable = 1). Returns the two lengths (28 and 16 bytes).
    pub fn setup(&self, out: &mut [u8]) -> Result<(usize, usize), Error> {
        let mut limits = [0u8; 20];
        let mut torque = [0u8; 8];
        for (i, id) in self.ids.iter().enumerate() {
            if let Some(slot) = limits.get_mut(5 * i) {
                *slot = *id;
            }
            if let Some(pair) = torque.get_mut(2 * i..2 * i + 2) {
                pair.copy_from_slice(&[*id, 1]);
            }
        }
        let first = sync_write(out, CW_ANGLE_LIMIT, 4, &limits)?;
        let rest = out.get_mut(first..).unwrap_or_default();
        let second = sync_write(rest, TORQUE_ENABLE, 1, &torque)?;
        Ok((first, second))
    }

    /// Torque off into `out`: one SYNC WRITE of Torque Enable = 0 to the four servos (16
    /// bytes), the end of every run on the PC's link and on the robot's chip.
    pub fn torque_off(&self, out: &mut [u8]) -> Result<usize, Error> {
        let mut entries = [0u8; 8];
        for (pair, id) in entries.chunks_exact_mut(2).zip(self.ids) {
            pair.copy_from_slice(&[id, 0]);
        }
        sync_write(out, TORQUE_ENABLE, 1, &entries)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn torque_off_by_hand() {
        let s = WheelServos::<f64>::paper();
        let mut out = [0u8; 16];
        assert_eq!(s.torque_off(&mut out), Ok(16));
        // FF FF, broadcast, length 4 + 2 L = 12, SYNC WRITE, address 24, 1 byte a servo, then
        // (ID, 0) for each servo, and the checksum: !(sum of the bytes after FF FF).
        let [a, b, c, d] = s.ids();
        let body = [0xFE, 12, 0x83, TORQUE_ENABLE, 1, a, 0, b, 0, c, 0, d, 0];
        let sum: u32 = body.iter().map(|&x| u32::from(x)).sum();
        assert_eq!(out[..2], [0xFF, 0xFF]);
        assert_eq!(out[2..15], body);
        assert_eq!(out[15], !(sum as u8));
    }

    #[test]
    fn registers_by_hand() {
        let s = WheelServos::<f64>::paper();
        let full = lf_core::AX12W_NO_LOAD_SPEED;
        // Half the no-load speed forward on every wheel: 511.5 rounds to 512; the mirrored
        // left wheels turn clockwise (bit 10).
        let c = s.command(&[full / 2.0; 4]).unwrap();
        assert_eq!(c.registers, [1024 + 512, 512, 1024 + 512, 512]);
        let step = full / 1023.0;
        assert!(
            c.quantization_error
                .iter()
                .all(|e| e.abs() <= step / 2.0 + 1e-12)
        );
        // Beyond the limit: clamped to 1023, the error says by how much.
        let c = s.command(&[-2.0 * full, 0.0, 0.0, 0.0]).unwrap();
        assert_eq!(c.registers[0], 1023);
        assert!((c.quantization_error[0] + full).abs() < 1e-9);
        assert_eq!(c.registers[1], 0);
        assert_eq!(s.command(&[f64::NAN, 0.0, 0.0, 0.0]), Err(Error::NonFinite));
    }

    #[test]
    fn the_robot_packet_and_setup() {
        let s = WheelServos::<f64>::paper();
        let mut b = [0u8; 64];
        let (n, registers) = s.sync_write(&[0.0, 1.0, -1.0, 0.0], &mut b).unwrap();
        assert_eq!(n, WHEEL_PACKET_LEN);
        assert_eq!(&b[..7], &[0xFF, 0xFF, 0xFE, 16, 0x83, MOVING_SPEED, 2]);
        // 1 rad/s is 1023 / 49.218 = 20.8 → 21 steps.
        assert_eq!(registers, [0, 21, 21, 0]);
        assert_eq!(&b[7..19], &[1, 0, 0, 2, 21, 0, 3, 21, 0, 4, 0, 0]);
        let (a, t) = s.setup(&mut b).unwrap();
        assert_eq!((a, t), (28, 16));
        assert_eq!(&b[..7], &[0xFF, 0xFF, 0xFE, 24, 0x83, CW_ANGLE_LIMIT, 4]);
        assert_eq!(
            &b[a..a + 7],
            &[0xFF, 0xFF, 0xFE, 12, 0x83, TORQUE_ENABLE, 1]
        );
        assert_eq!(
            WheelServos::new([1, 1, 2, 3], [Mount::Direct; 4], [1.0; 4], 10.0),
            Err(Error::BadConfiguration("two wheels share a servo ID"))
        );
        assert_eq!(
            WheelServos::new([1, 2, 3, 254], [Mount::Direct; 4], [1.0; 4], 10.0),
            Err(Error::InvalidId(254))
        );
    }
}
