//! The controller wire protocol: ASCII lines with a sequence number and a CRC-16, encoded into
//! caller-provided buffers and decoded from bytes without allocation (docs/protocol.md is the
//! contract; this module and [`crate::virtual_controller`] are its reference implementation).
//!
//! A line is `S ss SP CMD [SP arg]* '*' cccc LF` with `S` = `>` (host to controller) or `<`
//! (controller to host), `ss` the sequence number (2 hex digits), `cccc` the CRC-16 (4 hex digits)
//! of every byte from `S` up to, not including, `*`. The CRC is Klipper's (`crc16_ccitt` in
//! Klipper's `src/generic/crc16_ccitt.c`): polynomial 0x1021 reflected (0x8408), initial value
//! 0xFFFF, no final XOR, i.e. CRC-16/MCRF4XX, check value 0x6F91 for `123456789`.
//!
//! [`LineAssembler`] turns a byte stream into candidate lines and resynchronises at the next
//! start byte or line end on any garbage; [`decode_command`] and [`decode_reply`] check the CRC
//! and the syntax. Nothing here panics on any input (property-tested) or uses std.

/// Longest line, bytes, including the start byte and the terminator. Longer lines are discarded.
pub const MAX_LINE: usize = 80;
/// Protocol version reported by `ID`.
pub const PROTOCOL_VERSION: u16 = 1;
/// Start byte of a host-to-controller line.
pub const START_COMMAND: u8 = b'>';
/// Start byte of a controller-to-host line.
pub const START_REPLY: u8 = b'<';
/// Longest controller name in an `ID` reply, bytes.
pub const MAX_NAME: usize = 16;

/// CRC-16 as Klipper computes it (CRC-16/MCRF4XX: reflected 0x1021, init 0xFFFF, no final XOR).
pub fn crc16(bytes: &[u8]) -> u16 {
    let mut crc: u16 = 0xFFFF;
    for &b in bytes {
        let mut data = b ^ (crc & 0xFF) as u8;
        data ^= data << 4;
        let d = u16::from(data);
        crc = ((d << 8) | (crc >> 8)) ^ u16::from(data >> 4) ^ (d << 3);
    }
    crc
}

/// One of the controller's two axes (`1` or `2` on the wire).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum AxisSlot {
    /// Axis 1 (level on controller A, swing on controller B).
    One,
    /// Axis 2 (lift on controller A, rotary on controller B).
    Two,
}

impl AxisSlot {
    /// Both slots in wire order.
    pub const BOTH: [AxisSlot; 2] = [AxisSlot::One, AxisSlot::Two];

    /// Array index: 0 or 1.
    pub fn index(self) -> usize {
        match self {
            AxisSlot::One => 0,
            AxisSlot::Two => 1,
        }
    }

    /// Wire number: 1 or 2.
    pub fn number(self) -> u8 {
        self.index() as u8 + 1
    }

    fn from_number(n: u64) -> Option<Self> {
        match n {
            1 => Some(AxisSlot::One),
            2 => Some(AxisSlot::Two),
            _ => None,
        }
    }
}

/// Travel of an axis as configured on the controller (soft limits), microsteps.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WireTravel {
    /// Targets must lie in `min_usteps ..= max_usteps`.
    Limited {
        /// Lower end, microsteps.
        min_usteps: i32,
        /// Upper end, microsteps.
        max_usteps: i32,
    },
    /// No soft limits (rotary table).
    Continuous,
}

/// One axis of a move-to frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct AxisMove {
    /// Absolute target, microsteps.
    pub target_usteps: i32,
    /// Step rate toward the target, microsteps/s.
    pub rate_usteps_per_s: u32,
}

/// A host-to-controller command.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Command {
    /// `ID`: identify; answered by [`Reply::Identity`].
    Identify,
    /// `CF a L min max rate` or `CF a C rate`: configure an axis; answered by [`Reply::Ok`].
    ConfigureAxis {
        /// Which axis.
        axis: AxisSlot,
        /// Soft travel.
        travel: WireTravel,
        /// Highest step rate the host will command, microsteps/s.
        max_rate_usteps_per_s: u32,
    },
    /// `MV t1 r1 t2 r2`: move both axes toward absolute targets; answered by
    /// [`Reply::Position`] (positions before the new targets take effect).
    MoveTo([AxisMove; 2]),
    /// `QP`: query positions and status; answered by [`Reply::Position`].
    Query,
    /// `ST`: stop both axes where they are (targets := positions), drivers stay enabled.
    Stop,
    /// `ES`: emergency stop: no more steps, drivers disabled, latched until `EN 1`.
    EmergencyStop,
    /// `HM a rate`: home an axis on its lower limit switch at `rate` microsteps/s.
    Home {
        /// Which axis.
        axis: AxisSlot,
        /// Homing speed, microsteps/s.
        rate_usteps_per_s: u32,
    },
    /// `EN 1` / `EN 0`: enable / disable both drivers (`EN 1` also clears a latched emergency stop).
    Enable(bool),
}

/// Status flags of one axis (2 hex digits on the wire).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash)]
pub struct AxisStatus(pub u8);

impl AxisStatus {
    /// Driver enabled.
    pub const ENABLED: u8 = 0x01;
    /// Moving (position != target, or homing).
    pub const MOVING: u8 = 0x02;
    /// Homed since power-up.
    pub const HOMED: u8 = 0x04;
    /// Lower limit switch active.
    pub const LIMIT_MIN: u8 = 0x08;
    /// Upper limit switch active.
    pub const LIMIT_MAX: u8 = 0x10;
    /// The commanded rate was above the controller's own step-rate ceiling and was clamped.
    pub const RATE_CLAMPED: u8 = 0x20;
    /// Emergency stop latched.
    pub const ESTOP: u8 = 0x40;
    /// Homing in progress.
    pub const HOMING: u8 = 0x80;

    /// Whether all bits of `flag` are set.
    pub fn has(self, flag: u8) -> bool {
        self.0 & flag == flag
    }

    /// Whether a limit switch is active.
    pub fn at_limit(self) -> bool {
        self.0 & (Self::LIMIT_MIN | Self::LIMIT_MAX) != 0
    }
}

/// Positions and status of both axes, as sent in a `P` reply.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Feedback {
    /// Integrated positions, microsteps (axis 1, axis 2).
    pub positions_usteps: [i32; 2],
    /// Status flags (axis 1, axis 2).
    pub status: [AxisStatus; 2],
}

/// A controller's identity (`ID` reply).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Identity {
    /// Protocol version the controller speaks.
    pub protocol_version: u16,
    /// Number of axes (2).
    pub axes: u8,
    name: [u8; MAX_NAME],
    name_len: u8,
}

impl Identity {
    /// An identity; `None` if the name is empty, longer than [`MAX_NAME`] or has bytes other than
    /// ASCII letters, digits, `-`, `_`, `.`.
    pub fn new(protocol_version: u16, axes: u8, name: &str) -> Option<Self> {
        let bytes = name.as_bytes();
        if bytes.is_empty() || bytes.len() > MAX_NAME || !bytes.iter().all(|&b| name_byte(b)) {
            return None;
        }
        let mut buf = [0u8; MAX_NAME];
        buf[..bytes.len()].copy_from_slice(bytes);
        Some(Self {
            protocol_version,
            axes,
            name: buf,
            name_len: bytes.len() as u8,
        })
    }

    /// The controller's name.
    pub fn name(&self) -> &str {
        core::str::from_utf8(&self.name[..usize::from(self.name_len)]).unwrap_or("")
    }
}

fn name_byte(b: u8) -> bool {
    b.is_ascii_alphanumeric() || b == b'-' || b == b'_' || b == b'.'
}

/// A numbered error from the controller (`ER cc a`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ErrorCode {
    /// 01: the command line's CRC did not match (the host retransmits at once).
    Checksum,
    /// 02: unknown command, wrong field count, or a number out of range.
    Syntax,
    /// 03: no such axis, or the axis cannot do that (home without a switch).
    Axis,
    /// 04: the axis is not configured (`CF` first).
    NotConfigured,
    /// 05: target outside the configured travel.
    OutOfTravel,
    /// 06: rate above the configured maximum.
    Rate,
    /// 07: limit switch active in the direction of the commanded motion.
    Limit,
    /// 08: emergency stop latched (send `EN 1`).
    EmergencyStop,
    /// 09: drivers disabled (send `EN 1`).
    Disabled,
    /// 10: homing in progress on the axis.
    Busy,
    /// Any other code (a newer firmware).
    Other(u8),
}

impl ErrorCode {
    /// The wire number.
    pub fn number(self) -> u8 {
        match self {
            ErrorCode::Checksum => 1,
            ErrorCode::Syntax => 2,
            ErrorCode::Axis => 3,
            ErrorCode::NotConfigured => 4,
            ErrorCode::OutOfTravel => 5,
            ErrorCode::Rate => 6,
            ErrorCode::Limit => 7,
            ErrorCode::EmergencyStop => 8,
            ErrorCode::Disabled => 9,
            ErrorCode::Busy => 10,
            ErrorCode::Other(n) => n,
        }
    }

    /// From the wire number.
    pub fn from_number(n: u8) -> Self {
        match n {
            1 => ErrorCode::Checksum,
            2 => ErrorCode::Syntax,
            3 => ErrorCode::Axis,
            4 => ErrorCode::NotConfigured,
            5 => ErrorCode::OutOfTravel,
            6 => ErrorCode::Rate,
            7 => ErrorCode::Limit,
            8 => ErrorCode::EmergencyStop,
            9 => ErrorCode::Disabled,
            10 => ErrorCode::Busy,
            n => ErrorCode::Other(n),
        }
    }
}

/// A controller-to-host reply.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reply {
    /// `OK`: command accepted.
    Ok,
    /// `ID proto axes name`.
    Identity(Identity),
    /// `P p1 p2 s1 s2`.
    Position(Feedback),
    /// `ER cc a`: a numbered error; `axis` is 0 when no axis is concerned.
    Error {
        /// The error.
        code: ErrorCode,
        /// Axis number 1 or 2, or 0.
        axis: u8,
    },
}

/// Encoding failed: the buffer is too small (a [`MAX_LINE`] buffer never is).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("line does not fit the {capacity}-byte buffer")]
pub struct EncodeError {
    /// Capacity of the buffer given, bytes.
    pub capacity: usize,
}

/// Why a line was rejected.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum DecodeError {
    /// Bytes that do not start with a start byte, or a line cut by a new start byte.
    #[error("garbage before a start byte")]
    Garbage,
    /// The line exceeded [`MAX_LINE`] bytes.
    #[error("line longer than {MAX_LINE} bytes")]
    TooLong,
    /// No `*cccc` trailer, or the start byte is not the expected direction.
    #[error("malformed frame")]
    Framing,
    /// The CRC does not match.
    #[error("checksum mismatch: line says {received:04X}, computed {computed:04X}")]
    Checksum {
        /// CRC in the line.
        received: u16,
        /// CRC of the bytes.
        computed: u16,
    },
    /// The CRC matched but the content is not a valid command or reply.
    #[error("syntax error in a checksummed line")]
    Syntax,
}

impl DecodeError {
    /// The error a controller answers this with: `Checksum` for damaged lines, `Syntax` for
    /// well-framed nonsense.
    pub fn wire_code(self) -> ErrorCode {
        match self {
            DecodeError::Syntax => ErrorCode::Syntax,
            _ => ErrorCode::Checksum,
        }
    }
}

struct Writer<'a> {
    buf: &'a mut [u8],
    len: usize,
}

impl Writer<'_> {
    fn byte(&mut self, b: u8) -> Result<(), EncodeError> {
        let capacity = self.buf.len();
        let slot = self.buf.get_mut(self.len).ok_or(EncodeError { capacity })?;
        *slot = b;
        self.len += 1;
        Ok(())
    }
    fn bytes(&mut self, bs: &[u8]) -> Result<(), EncodeError> {
        bs.iter().try_for_each(|&b| self.byte(b))
    }
    fn uint(&mut self, mut v: u64) -> Result<(), EncodeError> {
        let mut tmp = [0u8; 20];
        let mut i = tmp.len();
        loop {
            i -= 1;
            tmp[i] = b'0' + (v % 10) as u8;
            v /= 10;
            if v == 0 {
                break;
            }
        }
        self.bytes(&tmp[i..])
    }
    fn int(&mut self, v: i64) -> Result<(), EncodeError> {
        if v < 0 {
            self.byte(b'-')?;
        }
        self.uint(v.unsigned_abs())
    }
    fn hex(&mut self, v: u16, digits: u32) -> Result<(), EncodeError> {
        const HEX: &[u8; 16] = b"0123456789ABCDEF";
        for i in (0..digits).rev() {
            self.byte(HEX[usize::from((v >> (4 * i)) & 0xF)])?;
        }
        Ok(())
    }
    fn sp(&mut self) -> Result<(), EncodeError> {
        self.byte(b' ')
    }
    fn finish(mut self) -> Result<usize, EncodeError> {
        let crc = crc16(&self.buf[..self.len]);
        self.byte(b'*')?;
        self.hex(crc, 4)?;
        self.byte(b'\n')?;
        Ok(self.len)
    }
}

/// Encodes `cmd` with sequence number `seq` into `out`; returns the line length in bytes
/// (including the terminating LF).
pub fn encode_command(seq: u8, cmd: &Command, out: &mut [u8]) -> Result<usize, EncodeError> {
    let mut w = Writer { buf: out, len: 0 };
    w.byte(START_COMMAND)?;
    w.hex(u16::from(seq), 2)?;
    w.sp()?;
    match *cmd {
        Command::Identify => w.bytes(b"ID")?,
        Command::ConfigureAxis {
            axis,
            travel,
            max_rate_usteps_per_s,
        } => {
            w.bytes(b"CF ")?;
            w.uint(u64::from(axis.number()))?;
            match travel {
                WireTravel::Limited {
                    min_usteps,
                    max_usteps,
                } => {
                    w.bytes(b" L ")?;
                    w.int(i64::from(min_usteps))?;
                    w.sp()?;
                    w.int(i64::from(max_usteps))?;
                }
                WireTravel::Continuous => w.bytes(b" C")?,
            }
            w.sp()?;
            w.uint(u64::from(max_rate_usteps_per_s))?;
        }
        Command::MoveTo(moves) => {
            w.bytes(b"MV")?;
            for m in moves {
                w.sp()?;
                w.int(i64::from(m.target_usteps))?;
                w.sp()?;
                w.uint(u64::from(m.rate_usteps_per_s))?;
            }
        }
        Command::Query => w.bytes(b"QP")?,
        Command::Stop => w.bytes(b"ST")?,
        Command::EmergencyStop => w.bytes(b"ES")?,
        Command::Home {
            axis,
            rate_usteps_per_s,
        } => {
            w.bytes(b"HM ")?;
            w.uint(u64::from(axis.number()))?;
            w.sp()?;
            w.uint(u64::from(rate_usteps_per_s))?;
        }
        Command::Enable(on) => w.bytes(if on { b"EN 1" } else { b"EN 0" })?,
    }
    w.finish()
}

/// Encodes `reply` with sequence number `seq` (`None`: `--`, for a reply to a line whose sequence
/// number could not be read) into `out`; returns the line length in bytes.
pub fn encode_reply(seq: Option<u8>, reply: &Reply, out: &mut [u8]) -> Result<usize, EncodeError> {
    let mut w = Writer { buf: out, len: 0 };
    w.byte(START_REPLY)?;
    match seq {
        Some(s) => w.hex(u16::from(s), 2)?,
        None => w.bytes(b"--")?,
    }
    w.sp()?;
    match reply {
        Reply::Ok => w.bytes(b"OK")?,
        Reply::Identity(id) => {
            w.bytes(b"ID ")?;
            w.uint(u64::from(id.protocol_version))?;
            w.sp()?;
            w.uint(u64::from(id.axes))?;
            w.sp()?;
            w.bytes(id.name().as_bytes())?;
        }
        Reply::Position(fb) => {
            w.bytes(b"P")?;
            for p in fb.positions_usteps {
                w.sp()?;
                w.int(i64::from(p))?;
            }
            for s in fb.status {
                w.sp()?;
                w.hex(u16::from(s.0), 2)?;
            }
        }
        Reply::Error { code, axis } => {
            w.bytes(b"ER ")?;
            let n = code.number();
            if n < 10 {
                w.byte(b'0')?;
            }
            w.uint(u64::from(n))?;
            w.sp()?;
            w.uint(u64::from(*axis))?;
        }
    }
    w.finish()
}

fn hex_value(b: u8) -> Option<u16> {
    match b {
        b'0'..=b'9' => Some(u16::from(b - b'0')),
        // Upper case only: accepting both would let a flipped 0x20 bit through the CRC check.
        b'A'..=b'F' => Some(u16::from(b - b'A' + 10)),
        _ => None,
    }
}

fn parse_hex(field: &[u8], digits: usize) -> Option<u16> {
    if field.len() != digits {
        return None;
    }
    field
        .iter()
        .try_fold(0u16, |acc, &b| Some((acc << 4) | hex_value(b)?))
}

fn parse_uint(field: &[u8]) -> Option<u64> {
    if field.is_empty() || field.len() > 19 {
        return None;
    }
    field.iter().try_fold(0u64, |acc, &b| {
        b.is_ascii_digit().then(|| acc * 10 + u64::from(b - b'0'))
    })
}

fn parse_i32(field: &[u8]) -> Option<i32> {
    let (neg, digits) = match field.split_first() {
        Some((b'-', rest)) => (true, rest),
        _ => (false, field),
    };
    let v = i64::try_from(parse_uint(digits)?).ok()?;
    i32::try_from(if neg { -v } else { v }).ok()
}

fn parse_u32(field: &[u8]) -> Option<u32> {
    u32::try_from(parse_uint(field)?).ok()
}

/// Splits a checked line into (start byte, seq field, body fields) after verifying the CRC.
/// `line` is what [`LineAssembler`] yields: from the start byte to before the terminator.
fn check_frame(line: &[u8], start: u8) -> Result<(&[u8], &[u8]), DecodeError> {
    if line.first() != Some(&start) {
        return Err(DecodeError::Framing);
    }
    if line.len() < 5 + 4 {
        return Err(DecodeError::Framing);
    }
    let star = line.len() - 5;
    if line[star] != b'*' {
        return Err(DecodeError::Framing);
    }
    let received = parse_hex(&line[star + 1..], 4).ok_or(DecodeError::Framing)?;
    let computed = crc16(&line[..star]);
    if received != computed {
        return Err(DecodeError::Checksum { received, computed });
    }
    let payload = &line[1..star];
    // payload = "ss CMD ..."
    if payload.len() < 4 || payload[2] != b' ' {
        return Err(DecodeError::Syntax);
    }
    Ok((&payload[..2], &payload[3..]))
}

/// Reads the sequence number of a command line without checking anything else (for replying to a
/// damaged line): `Some` if bytes 1-2 are hex digits.
pub fn peek_seq(line: &[u8]) -> Option<u8> {
    line.get(1..3)
        .and_then(|f| parse_hex(f, 2))
        .map(|v| v as u8)
}

struct Fields<'a> {
    it: core::slice::Split<'a, u8, fn(&u8) -> bool>,
}

impl<'a> Fields<'a> {
    fn new(body: &'a [u8]) -> Self {
        fn is_space(b: &u8) -> bool {
            *b == b' '
        }
        Self {
            it: body.split(is_space as fn(&u8) -> bool),
        }
    }
    fn next(&mut self) -> Result<&'a [u8], DecodeError> {
        match self.it.next() {
            Some(f) if !f.is_empty() => Ok(f),
            _ => Err(DecodeError::Syntax),
        }
    }
    fn end(mut self) -> Result<(), DecodeError> {
        match self.it.next() {
            None => Ok(()),
            Some(_) => Err(DecodeError::Syntax),
        }
    }
}

fn syn<T>(v: Option<T>) -> Result<T, DecodeError> {
    v.ok_or(DecodeError::Syntax)
}

/// Decodes a host-to-controller line (start byte up to, not including, the terminator).
pub fn decode_command(line: &[u8]) -> Result<(u8, Command), DecodeError> {
    let (seq, body) = check_frame(line, START_COMMAND)?;
    let seq = syn(parse_hex(seq, 2))? as u8;
    let mut f = Fields::new(body);
    let cmd = match f.next()? {
        b"ID" => Command::Identify,
        b"CF" => {
            let axis = syn(parse_uint(f.next()?).and_then(AxisSlot::from_number))?;
            let travel = match f.next()? {
                b"L" => {
                    let min_usteps = syn(parse_i32(f.next()?))?;
                    let max_usteps = syn(parse_i32(f.next()?))?;
                    if min_usteps > max_usteps {
                        return Err(DecodeError::Syntax);
                    }
                    WireTravel::Limited {
                        min_usteps,
                        max_usteps,
                    }
                }
                b"C" => WireTravel::Continuous,
                _ => return Err(DecodeError::Syntax),
            };
            let max_rate_usteps_per_s = syn(parse_u32(f.next()?))?;
            Command::ConfigureAxis {
                axis,
                travel,
                max_rate_usteps_per_s,
            }
        }
        b"MV" => {
            let mut moves = [AxisMove::default(); 2];
            for m in &mut moves {
                m.target_usteps = syn(parse_i32(f.next()?))?;
                m.rate_usteps_per_s = syn(parse_u32(f.next()?))?;
            }
            Command::MoveTo(moves)
        }
        b"QP" => Command::Query,
        b"ST" => Command::Stop,
        b"ES" => Command::EmergencyStop,
        b"HM" => {
            let axis = syn(parse_uint(f.next()?).and_then(AxisSlot::from_number))?;
            let rate_usteps_per_s = syn(parse_u32(f.next()?))?;
            Command::Home {
                axis,
                rate_usteps_per_s,
            }
        }
        b"EN" => match f.next()? {
            b"1" => Command::Enable(true),
            b"0" => Command::Enable(false),
            _ => return Err(DecodeError::Syntax),
        },
        _ => return Err(DecodeError::Syntax),
    };
    f.end()?;
    Ok((seq, cmd))
}

/// Decodes a controller-to-host line; the sequence number is `None` for `--`.
pub fn decode_reply(line: &[u8]) -> Result<(Option<u8>, Reply), DecodeError> {
    let (seq, body) = check_frame(line, START_REPLY)?;
    let seq = if seq == b"--" {
        None
    } else {
        Some(syn(parse_hex(seq, 2))? as u8)
    };
    let mut f = Fields::new(body);
    let reply = match f.next()? {
        b"OK" => Reply::Ok,
        b"ID" => {
            let proto = syn(parse_uint(f.next()?).and_then(|v| u16::try_from(v).ok()))?;
            let axes = syn(parse_uint(f.next()?).and_then(|v| u8::try_from(v).ok()))?;
            let name = core::str::from_utf8(f.next()?).map_err(|_| DecodeError::Syntax)?;
            Reply::Identity(syn(Identity::new(proto, axes, name))?)
        }
        b"P" => {
            let mut fb = Feedback::default();
            for p in &mut fb.positions_usteps {
                *p = syn(parse_i32(f.next()?))?;
            }
            for s in &mut fb.status {
                *s = AxisStatus(syn(parse_hex(f.next()?, 2))? as u8);
            }
            Reply::Position(fb)
        }
        b"ER" => {
            let code = f.next()?;
            if code.len() != 2 {
                return Err(DecodeError::Syntax);
            }
            let code = syn(parse_uint(code))? as u8;
            let axis = syn(parse_uint(f.next()?).filter(|&a| a <= 2))? as u8;
            Reply::Error {
                code: ErrorCode::from_number(code),
                axis,
            }
        }
        _ => return Err(DecodeError::Syntax),
    };
    f.end()?;
    Ok((seq, reply))
}

/// Assembles bytes into lines and resynchronises on garbage: a line starts at a start byte
/// (`>` or `<`) and ends at LF or CR; bytes outside a line, a line cut short by a new start byte,
/// and an over-long line are reported once as an error and dropped. Empty lines are ignored.
#[derive(Debug, Clone)]
pub struct LineAssembler {
    buf: [u8; MAX_LINE],
    len: usize,
    in_line: bool,
    garbage: bool,
    too_long: bool,
}

impl Default for LineAssembler {
    fn default() -> Self {
        Self::new()
    }
}

/// What [`LineAssembler::push`] found.
#[derive(Debug, PartialEq, Eq)]
pub enum Assembled<'a> {
    /// Nothing complete yet.
    Pending,
    /// A complete candidate line: start byte up to, not including, the terminator.
    Line(&'a [u8]),
    /// Bytes were dropped (garbage, cut line or over-long line).
    Dropped(DecodeError),
}

impl LineAssembler {
    /// An empty assembler.
    pub const fn new() -> Self {
        Self {
            buf: [0; MAX_LINE],
            len: 0,
            in_line: false,
            garbage: false,
            too_long: false,
        }
    }

    /// Forgets any partial line.
    pub fn clear(&mut self) {
        *self = Self::new();
    }

    /// Feeds one byte.
    pub fn push(&mut self, b: u8) -> Assembled<'_> {
        match b {
            b'\n' | b'\r' => {
                let was_line = self.in_line;
                let len = self.len;
                let garbage = self.garbage;
                let too_long = self.too_long;
                self.in_line = false;
                self.len = 0;
                self.garbage = false;
                self.too_long = false;
                if too_long {
                    Assembled::Dropped(DecodeError::TooLong)
                } else if was_line {
                    Assembled::Line(&self.buf[..len])
                } else if garbage {
                    Assembled::Dropped(DecodeError::Garbage)
                } else {
                    Assembled::Pending
                }
            }
            START_COMMAND | START_REPLY => {
                let cut = self.in_line || self.garbage;
                let too_long = self.too_long;
                self.in_line = true;
                self.too_long = false;
                self.garbage = false;
                self.buf[0] = b;
                self.len = 1;
                if too_long {
                    Assembled::Dropped(DecodeError::TooLong)
                } else if cut {
                    Assembled::Dropped(DecodeError::Garbage)
                } else {
                    Assembled::Pending
                }
            }
            _ => {
                if !self.in_line {
                    self.garbage = true;
                } else if self.len + 1 >= MAX_LINE {
                    // The terminator must fit too.
                    self.too_long = true;
                } else if !self.too_long {
                    self.buf[self.len] = b;
                    self.len += 1;
                }
                Assembled::Pending
            }
        }
    }
}

#[cfg(test)]
mod tests;
