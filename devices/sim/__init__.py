"""devices.sim: the simulated armatures — a Dynamixel Protocol 2.0 chain answering real bytes
(bus, servo; on a pty or TCP) and a serial board streaming a take, so tests and demos drive
the real dynamixel-sdk and pyserial with no hardware."""
