"""SA1 on a Modbus relay module: one coil routes the accelerometers («a») or the ДУС («ω») to the
voltmeters. A switch that silently stays put would corrupt every reading after it, so each switch is
read back and a mismatch is an error.
"""

from __future__ import annotations

from typing import Self

from drivers.modbus_link import ModbusLink, identify
from drivers.texts import said
from drivers.vocabulary import SA1_POSITIONS
from drivers.vocabulary import Sa1Position as Position


class ModbusRelay:
    """SA1 as a `drivers.protocols.Switch`, over Modbus TCP (``host``, ``port``) or RTU (a serial
    ``port`` with ``baudrate``, ``parity``, ``stopbits``).

    ``omega_when_coil_on`` gives the wiring: True means an energised coil selects «ω».
    Made safe (`drivers.protocols.SafeState`) at «a», once what moves has stopped.
    """

    safe_priority = 1

    def __init__(
        self,
        name: str = "sa1",
        *,
        host: str | None = None,
        port: int | str | None = None,
        baudrate: int = 19200,
        parity: str = "E",
        stopbits: int = 1,
        unit: int = 2,
        coil_address: int = 0,
        omega_when_coil_on: bool = True,
        timeout_s: float = 1.0,
    ) -> None:
        self.name = name
        self.coil_address = coil_address
        self.omega_when_coil_on = omega_when_coil_on
        self._link = ModbusLink(
            name,
            host=host,
            port=port,
            baudrate=baudrate,
            parity=parity,
            stopbits=stopbits,
            unit=unit,
            timeout_s=timeout_s,
        )

    @property
    def where(self) -> str:
        return self._link.where

    def identity(self) -> str:
        """See `drivers.modbus_link.identify`; the link is proven by reading the coil."""
        return identify(self._link, lambda: self._link.read_coils(self.coil_address))

    def set_position(self, position: Position) -> None:
        """Switch SA1 and confirm by reading the coil back."""
        if position not in SA1_POSITIONS:
            raise ValueError(f"SA1 position must be 'a' or 'omega', not {position!r}")
        coil = (position == "omega") == self.omega_when_coil_on
        sent = said("modbus.write_coil", address=self.coil_address, value=int(coil))
        self._link.write_coil(self.coil_address, coil, sent=sent)
        state = self._link.read_coils(self.coil_address)[0]
        if state != coil:
            raise self._link.error(
                said(
                    "driver.relay_stuck",
                    address=self.coil_address,
                    state=int(state),
                    position=position,
                ),
                sent=sent,
            )

    def position(self) -> Position:
        state = self._link.read_coils(self.coil_address)[0]
        return "omega" if state == self.omega_when_coil_on else "a"

    def make_safe(self) -> None:
        self.set_position("a")

    def close(self) -> None:
        self._link.close()

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *_: object) -> None:
        self.close()
