"""Wire protocols of B2P2's serial devices (pure Python, no ROS).

- :mod:`b2p2_core.protocols.crc`: CRC-16/CCITT-FALSE.
- :mod:`b2p2_core.protocols.sensor_board`: the sensor board's binary frame stream
  (encoder for the simulator, incremental resynchronising decoder for the driver).
- :mod:`b2p2_core.protocols.motor_board`: the motor power boards' AT command set over
  RS232 (command formatting, reply parsing, line splitting);
  :mod:`b2p2_core.protocols.motor_board_client`: the host side (the driver's client);
  :mod:`b2p2_core.protocols.motor_board_emulator`: a board emulator for the simulator and
  the tests.

The full specification is b2p2_control/doc/serial_protocols.md.
"""
