//! An emulated Dynamixel AX-12W on a Protocol 1.0 bus: the control table fields that matter
//! (e-manual), the answers of a servo at status return level 2 (every instruction addressed to
//! its own ID, none to the broadcast ID), and wheel mode.

use lf_dynamixel::{BROADCAST_ID, Instruction, ax12w, checksum};

/// The AX-12W's model number (control table address 0).
pub const MODEL_NUMBER: u16 = 44;

/// Bytes of the emulated control table (EEPROM and RAM areas, addresses 0 … 49).
pub const TABLE_LEN: usize = 50;

/// The error bit for an instruction the servo does not know.
const INSTRUCTION_ERROR: u8 = 0x40;

/// The error bit for a read or write out of the table.
const RANGE_ERROR: u8 = 0x08;

/// One servo's control table.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Servo {
    table: [u8; TABLE_LEN],
}

impl Servo {
    /// A servo of ID `id` as it leaves the factory: joint mode (CCW limit 1023), torque off,
    /// status return level 2.
    pub fn new(id: u8) -> Self {
        let mut table = [0u8; TABLE_LEN];
        table[usize::from(ax12w::MODEL_NUMBER)..][..2].copy_from_slice(&MODEL_NUMBER.to_le_bytes());
        table[usize::from(ax12w::ID)] = id;
        table[4] = 1; // baud rate register: 1 Mbps
        table[usize::from(ax12w::CCW_ANGLE_LIMIT)..][..2].copy_from_slice(&1023u16.to_le_bytes());
        table[usize::from(ax12w::STATUS_RETURN_LEVEL)] = 2;
        Self { table }
    }

    /// Its ID.
    pub fn id(&self) -> u8 {
        self.table[usize::from(ax12w::ID)]
    }

    fn word(&self, address: u8) -> u16 {
        let a = usize::from(address);
        u16::from_le_bytes([self.table[a], self.table[a + 1]])
    }

    /// Both angle limits 0.
    pub fn wheel_mode(&self) -> bool {
        self.word(ax12w::CW_ANGLE_LIMIT) == 0 && self.word(ax12w::CCW_ANGLE_LIMIT) == 0
    }

    /// Torque Enable set.
    pub fn torque(&self) -> bool {
        self.table[usize::from(ax12w::TORQUE_ENABLE)] != 0
    }

    /// The Moving Speed register the servo turns at: as written in wheel mode with torque on,
    /// else 0.
    pub fn turning(&self) -> u16 {
        if self.wheel_mode() && self.torque() {
            self.word(ax12w::MOVING_SPEED)
        } else {
            0
        }
    }

    fn write(&mut self, address: u8, data: &[u8]) -> u8 {
        let a = usize::from(address);
        match self.table.get_mut(a..a + data.len()) {
            Some(slot) => {
                slot.copy_from_slice(data);
                // Present Speed follows Moving Speed (an ideal servo).
                let turning = self.turning().to_le_bytes();
                let p = usize::from(ax12w::PRESENT_SPEED);
                self.table[p..p + 2].copy_from_slice(&turning);
                0
            }
            None => RANGE_ERROR,
        }
    }

    /// Answers one instruction packet (`id`, instruction, parameters) into `out` as the
    /// servo would: the status packet's length, 0 for none.
    pub fn handle(&mut self, id: u8, instruction: u8, params: &[u8], out: &mut Vec<u8>) {
        let me = self.id();
        if id == BROADCAST_ID {
            if instruction == Instruction::SyncWrite as u8 {
                self.sync_write(params);
            } else if instruction == Instruction::Write as u8
                && let Some((&address, data)) = params.split_first()
            {
                self.write(address, data);
            }
            return;
        }
        if id != me {
            return;
        }
        let (error, data): (u8, &[u8]) = if instruction == Instruction::Ping as u8 {
            (0, &[])
        } else if instruction == Instruction::Read as u8 {
            match params {
                [address, length] => {
                    let a = usize::from(*address);
                    match self.table.get(a..a + usize::from(*length)) {
                        Some(bytes) => (0, bytes),
                        None => (RANGE_ERROR, &[]),
                    }
                }
                _ => (INSTRUCTION_ERROR, &[]),
            }
        } else if instruction == Instruction::Write as u8 {
            match params.split_first() {
                Some((&address, data)) => (self.write(address, data), &[]),
                None => (INSTRUCTION_ERROR, &[]),
            }
        } else {
            (INSTRUCTION_ERROR, &[])
        };
        let level = self.table[usize::from(ax12w::STATUS_RETURN_LEVEL)];
        let answers = level >= 2
            || instruction == Instruction::Ping as u8
            || (level == 1 && instruction == Instruction::Read as u8);
        if answers {
            let data = data.to_vec();
            status(out, me, error, &data);
        }
    }

    /// A SYNC WRITE's parameters: start address, length per servo, then ID and data each.
    fn sync_write(&mut self, params: &[u8]) {
        let [address, length, rest @ ..] = params else {
            return;
        };
        let per = 1 + usize::from(*length);
        for entry in rest.chunks_exact(per) {
            if let Some((&id, data)) = entry.split_first()
                && id == self.id()
            {
                self.write(*address, data);
            }
        }
    }
}

/// Appends a status packet `0xFF 0xFF ID LENGTH ERROR PARAM… CHECKSUM`.
pub fn status(out: &mut Vec<u8>, id: u8, error: u8, params: &[u8]) {
    let start = out.len();
    out.extend_from_slice(&[0xFF, 0xFF, id, (params.len() + 2) as u8, error]);
    out.extend_from_slice(params);
    let sum = checksum(out.get(start + 2..).unwrap_or_default());
    out.push(sum);
}

#[cfg(test)]
mod tests {
    use super::*;
    use lf_dynamixel::{WheelServos, parse_status, ping, read, write};

    fn answer(s: &mut Servo, packet: &[u8]) -> Vec<u8> {
        let (p, _) = lf_dynamixel::parse_packet(packet).unwrap();
        let mut out = Vec::new();
        s.handle(p.id, p.code, p.params, &mut out);
        out
    }

    #[test]
    fn a_servo_answers_as_an_ax12w() {
        let mut s = Servo::new(3);
        let mut buf = [0u8; 32];
        let n = ping(&mut buf, 3).unwrap();
        let a = answer(&mut s, &buf[..n]);
        assert_eq!(a, [0xFF, 0xFF, 3, 2, 0, !(3u8 + 2)]);
        let n = ping(&mut buf, 4).unwrap();
        assert!(answer(&mut s, &buf[..n]).is_empty(), "another ID");
        let n = read(&mut buf, 3, ax12w::MODEL_NUMBER, 2).unwrap();
        let a = answer(&mut s, &buf[..n]);
        let (id, err, params, _) = parse_status(&a).unwrap();
        assert_eq!((id, err.0, params), (3, 0, &[44u8, 0][..]));
        let n = write(&mut buf, 3, ax12w::TORQUE_ENABLE, &[1]).unwrap();
        assert_eq!(answer(&mut s, &buf[..n]).len(), 6);
        assert!(s.torque());
    }

    #[test]
    fn wheels_turn_only_in_wheel_mode_with_torque_on() {
        let servos = WheelServos::<f64>::paper();
        let mut bus: Vec<Servo> = servos.ids().iter().map(|&id| Servo::new(id)).collect();
        let mut buf = [0u8; 64];
        let (n, registers) = servos
            .sync_write(&[5.0, -5.0, 5.0, -5.0], &mut buf)
            .unwrap();
        let (p, _) = lf_dynamixel::parse_packet(&buf[..n]).unwrap();
        let mut out = Vec::new();
        for s in &mut bus {
            s.handle(p.id, p.code, p.params, &mut out);
        }
        assert!(out.is_empty(), "no answer to a broadcast");
        assert!(
            bus.iter().all(|s| s.turning() == 0),
            "joint mode, torque off"
        );
        let (a, b) = servos.setup(&mut buf).unwrap();
        for packet in [&buf[..a], &buf[a..a + b]] {
            let (p, _) = lf_dynamixel::parse_packet(packet).unwrap();
            for s in &mut bus {
                s.handle(p.id, p.code, p.params, &mut out);
            }
        }
        let (n, _) = servos
            .sync_write(&[5.0, -5.0, 5.0, -5.0], &mut buf)
            .unwrap();
        let (p, _) = lf_dynamixel::parse_packet(&buf[..n]).unwrap();
        for s in &mut bus {
            s.handle(p.id, p.code, p.params, &mut out);
        }
        let turning: Vec<u16> = bus.iter().map(Servo::turning).collect();
        assert_eq!(turning, registers);
    }
}
