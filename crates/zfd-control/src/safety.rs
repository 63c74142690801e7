//! The safety and saturation bits of a tick.

bitflags::bitflags! {
    /// Safety and saturation bits of one tick (a [`TickRecord`](crate::TickRecord)'s
    /// `safety` holds their [`bits`](SafetyFlags::bits)).
    #[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
    pub struct SafetyFlags: u32 {
        /// A virtual wall (position limit) pushed back.
        const WALL = 1;
        /// The velocity limit added damping.
        const VELOCITY_LIMIT = 1 << 1;
        /// A motor torque was saturated.
        const TORQUE_SATURATED = 1 << 2;
        /// A current reference was limited.
        const CURRENT_SATURATED = 1 << 3;
        /// An inverter voltage limit was active.
        const VOLTAGE_SATURATED = 1 << 4;
        /// The runaway detector fired (the arm is being brought to rest).
        const RUNAWAY = 1 << 5;
        /// A sensor value was NaN or out of range: safe stop.
        const SENSOR_FAULT = 1 << 6;
        /// The brakes are engaged.
        const BRAKED = 1 << 7;
        /// The fall detector fired (the arm holds the pose where it began
        /// to fall).
        const FALL = 1 << 8;
        /// The collision detector fired (the arm holds where it was).
        const COLLISION = 1 << 9;
        /// Any saturation bit.
        const SATURATIONS = Self::TORQUE_SATURATED.bits()
            | Self::CURRENT_SATURATED.bits()
            | Self::VOLTAGE_SATURATED.bits();
        /// Any safety-event bit.
        const EVENTS = Self::WALL.bits()
            | Self::VELOCITY_LIMIT.bits()
            | Self::RUNAWAY.bits()
            | Self::SENSOR_FAULT.bits()
            | Self::FALL.bits()
            | Self::COLLISION.bits();
    }
}

impl SafetyFlags {
    /// The single bits with their names in snake case (`wall`,
    /// `velocity_limit`, ...; Python's `trace.flags`), in bit order.
    pub fn named_bits() -> impl Iterator<Item = (&'static str, SafetyFlags)> {
        const SNAKE: [&str; 10] = [
            "wall",
            "velocity_limit",
            "torque_saturated",
            "current_saturated",
            "voltage_saturated",
            "runaway",
            "sensor_fault",
            "braked",
            "fall",
            "collision",
        ];
        SNAKE
            .into_iter()
            .enumerate()
            .map(|(i, name)| (name, SafetyFlags::from_bits_retain(1 << i)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use bitflags::Flags;

    #[test]
    fn the_snake_names_are_the_flags_names() {
        let singles: Vec<_> = SafetyFlags::FLAGS
            .iter()
            .filter(|f| f.value().bits().count_ones() == 1)
            .collect();
        let named: Vec<_> = SafetyFlags::named_bits().collect();
        assert_eq!(singles.len(), named.len());
        for (f, (snake, bit)) in singles.iter().zip(&named) {
            assert_eq!(f.name().to_ascii_lowercase(), *snake);
            assert_eq!(*f.value(), *bit);
        }
    }
}
