"""One simulated X-series servo: its control table and how reads and writes touch it.

The table follows the X-series (XM430 and kin) Protocol 2.0 layout. The shaft angle is
free (torque is off in puppetry: the performer turns the horn); Present Position (132)
reports it as the servo does: reversed when Drive Mode bit 0 is set, then plus Homing
Offset (20), a signed 32-bit multi-turn value."""
from __future__ import annotations

import struct
from dataclasses import dataclass

from devices import protocol2 as p2
from devices.dynamixel_models import supports_fast_read


@dataclass(frozen=True, slots=True)
class Register:
    name: str
    address: int
    size: int
    writable: bool
    eeprom: bool              # EEPROM registers accept writes only while torque is off
    default: int = 0
    signed: bool = False


def _reg(name: str, address: int, size: int, access: str, area: str, default: int = 0,
         signed: bool = False) -> Register:
    return Register(name, address, size, access == "RW", area == "EEPROM", default, signed)


X_SERIES = (
    _reg("model_number", 0, 2, "R", "EEPROM", 1030),
    _reg("model_information", 2, 4, "R", "EEPROM"),
    _reg("firmware_version", 6, 1, "R", "EEPROM", 38),
    _reg("id", 7, 1, "RW", "EEPROM", 1),
    _reg("baud_rate", 8, 1, "RW", "EEPROM", 1),
    _reg("return_delay_time", 9, 1, "RW", "EEPROM", 250),
    _reg("drive_mode", 10, 1, "RW", "EEPROM"),
    _reg("operating_mode", 11, 1, "RW", "EEPROM", 3),
    _reg("secondary_id", 12, 1, "RW", "EEPROM", 255),
    _reg("protocol_type", 13, 1, "RW", "EEPROM", 2),
    _reg("homing_offset", 20, 4, "RW", "EEPROM", 0, True),
    _reg("moving_threshold", 24, 4, "RW", "EEPROM", 10),
    _reg("temperature_limit", 31, 1, "RW", "EEPROM", 80),
    _reg("max_voltage_limit", 32, 2, "RW", "EEPROM", 160),
    _reg("min_voltage_limit", 34, 2, "RW", "EEPROM", 95),
    _reg("pwm_limit", 36, 2, "RW", "EEPROM", 885),
    _reg("current_limit", 38, 2, "RW", "EEPROM", 1193),
    _reg("velocity_limit", 44, 4, "RW", "EEPROM", 200),
    _reg("max_position_limit", 48, 4, "RW", "EEPROM", 4095),
    _reg("min_position_limit", 52, 4, "RW", "EEPROM", 0),
    _reg("shutdown", 63, 1, "RW", "EEPROM", 52),
    _reg("torque_enable", 64, 1, "RW", "RAM"),
    _reg("led", 65, 1, "RW", "RAM"),
    _reg("status_return_level", 68, 1, "RW", "RAM", 2),
    _reg("registered_instruction", 69, 1, "R", "RAM"),
    _reg("hardware_error_status", 70, 1, "R", "RAM"),
    _reg("velocity_i_gain", 76, 2, "RW", "RAM", 1920),
    _reg("velocity_p_gain", 78, 2, "RW", "RAM", 100),
    _reg("position_d_gain", 80, 2, "RW", "RAM"),
    _reg("position_i_gain", 82, 2, "RW", "RAM"),
    _reg("position_p_gain", 84, 2, "RW", "RAM", 800),
    _reg("feedforward_2nd_gain", 88, 2, "RW", "RAM"),
    _reg("feedforward_1st_gain", 90, 2, "RW", "RAM"),
    _reg("bus_watchdog", 98, 1, "RW", "RAM"),
    _reg("goal_pwm", 100, 2, "RW", "RAM", 885, True),
    _reg("goal_current", 102, 2, "RW", "RAM", 1193, True),
    _reg("goal_velocity", 104, 4, "RW", "RAM", 0, True),
    _reg("profile_acceleration", 108, 4, "RW", "RAM"),
    _reg("profile_velocity", 112, 4, "RW", "RAM"),
    _reg("goal_position", 116, 4, "RW", "RAM", 0, True),
    _reg("realtime_tick", 120, 2, "R", "RAM"),
    _reg("moving", 122, 1, "R", "RAM"),
    _reg("moving_status", 123, 1, "R", "RAM"),
    _reg("present_pwm", 124, 2, "R", "RAM", 0, True),
    _reg("present_current", 126, 2, "R", "RAM", 0, True),
    _reg("present_velocity", 128, 4, "R", "RAM", 0, True),
    _reg("present_position", 132, 4, "R", "RAM", 0, True),
    _reg("velocity_trajectory", 136, 4, "R", "RAM", 0, True),
    _reg("position_trajectory", 140, 4, "R", "RAM", 0, True),
    _reg("present_input_voltage", 144, 2, "R", "RAM", 120),
    _reg("present_temperature", 146, 1, "R", "RAM", 31),
)
REGISTERS = {r.name: r for r in X_SERIES}
TABLE_SIZE = 147
# which register each byte of the table belongs to (None: reserved)
_OWNER: list[Register | None] = [None] * TABLE_SIZE
for _r in X_SERIES:
    _OWNER[_r.address:_r.address + _r.size] = [_r] * _r.size

BAUD_RATES = {0: 9600, 1: 57_600, 2: 115_200, 3: 1_000_000, 4: 2_000_000,
              5: 3_000_000, 6: 4_000_000, 7: 4_500_000}
BAUD_CODES = {b: c for c, b in BAUD_RATES.items()}

_POS = REGISTERS["present_position"]


class SimServo:
    """Control table plus shaft angle of one servo. Not thread-safe: the bus locks."""

    def __init__(self, dxl_id: int, model_number: int = 1030, firmware: int = 38,
                 position: int = 0, *, return_delay: int = 0, baud: int = 1_000_000) -> None:
        if not 0 <= dxl_id <= p2.MAX_ID:
            raise ValueError(f"servo id {dxl_id} is outside 0-{p2.MAX_ID}")
        if baud not in BAUD_CODES:
            raise ValueError(f"baud {baud} is not an X-series rate ({sorted(BAUD_CODES)})")
        self.table = bytearray(TABLE_SIZE)
        self._defaults(eeprom=True)
        self._defaults(eeprom=False)
        self.set("model_number", model_number)
        self.set("firmware_version", firmware)
        self.set("id", dxl_id)
        self.set("baud_rate", BAUD_CODES[baud])
        self.set("return_delay_time", return_delay)
        self.shaft = int(position)          # encoder ticks, multi-turn, before drive mode/offset
        self._registered: tuple[int, bytes] | None = None

    # -- plain access ------------------------------------------------------------------

    def get(self, name: str) -> int:
        r = REGISTERS[name]
        return int.from_bytes(self.table[r.address:r.address + r.size], "little", signed=r.signed)

    def set(self, name: str, value: int) -> None:
        r = REGISTERS[name]
        self.table[r.address:r.address + r.size] = int(value).to_bytes(r.size, "little", signed=r.signed)

    def _defaults(self, eeprom: bool) -> None:
        for r in X_SERIES:
            if r.eeprom == eeprom:
                self.set(r.name, r.default)

    @property
    def dxl_id(self) -> int:
        return self.table[7]

    @property
    def baud(self) -> int:
        return BAUD_RATES.get(self.table[8], 0)

    @property
    def return_delay_s(self) -> float:
        return self.table[9] * 2e-6

    @property
    def status_return_level(self) -> int:
        return self.table[68]

    @property
    def fast_read(self) -> bool:
        return supports_fast_read(self.get("model_number"), self.table[6])

    def present_position(self) -> int:
        ticks = -self.shaft if self.table[10] & 1 else self.shaft
        ticks += self.get("homing_offset")
        return (ticks + 2**31) % 2**32 - 2**31        # what a signed int32 register holds

    # -- the instructions ----------------------------------------------------------------

    def read(self, address: int, length: int, now: float) -> tuple[int, bytes]:
        """(error number, data) for a Read of `length` bytes at `address`."""
        if length < 1 or address + length > TABLE_SIZE:
            return p2.ERR_ACCESS, b""
        if address < _POS.address + _POS.size and address + length > _POS.address:
            self.table[132:136] = struct.pack("<i", self.present_position())
        self.set("realtime_tick", int(now * 1000) % 32768)
        return 0, bytes(self.table[address:address + length])

    def check_write(self, address: int, data: bytes) -> int:
        """The error number a Write of `data` at `address` would get (0: it is allowed)."""
        if not data or address + len(data) > TABLE_SIZE:
            return p2.ERR_DATA_LENGTH if not data else p2.ERR_ACCESS
        for owner in _OWNER[address:address + len(data)]:
            if owner is None or not owner.writable or (owner.eeprom and self.table[64]):
                return p2.ERR_ACCESS
        if address <= 7 < address + len(data) and data[7 - address] > p2.MAX_ID:
            return p2.ERR_DATA_RANGE
        if address <= 8 < address + len(data) and data[8 - address] not in BAUD_RATES:
            return p2.ERR_DATA_RANGE
        return 0

    def write(self, address: int, data: bytes) -> int:
        error = self.check_write(address, data)
        if not error:
            self.table[address:address + len(data)] = data
        return error

    def reg_write(self, address: int, data: bytes) -> int:
        error = self.check_write(address, data)
        if not error:
            self._registered = (address, bytes(data))
            self.table[69] = 1
        return error

    def action(self) -> None:
        if self._registered is not None:
            self.write(*self._registered)
            self._registered, self.table[69] = None, 0

    def reboot(self) -> None:
        """RAM returns to its power-on values; EEPROM and the shaft stay."""
        self._defaults(eeprom=False)
        self._registered = None

    def factory_reset(self, option: int) -> int:
        """0xFF: everything, 0x01: all but ID, 0x02: all but ID and baud rate."""
        if option not in (0xFF, 0x01, 0x02):
            return p2.ERR_DATA_RANGE
        if self.table[64]:
            return p2.ERR_ACCESS
        keep = {0xFF: (), 0x01: ("id",), 0x02: ("id", "baud_rate")}[option]
        kept = {name: self.get(name) for name in keep + ("model_number", "firmware_version")}
        self._defaults(eeprom=True)
        self._defaults(eeprom=False)
        for name, value in kept.items():
            self.set(name, value)
        return 0

    def clear_multi_turn(self) -> None:
        """Clear (0x10, option 01 'DXL"'): the position keeps only its angle within one turn."""
        self.shaft %= 4096
