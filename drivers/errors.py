"""The error every driver raises: it names the instrument, its port and what was sent."""

from __future__ import annotations

from drivers.texts import Said, render, said, verbatim


class DriverError(Exception):
    """An instrument did not answer as it should.

    The message always names the instrument (its station name, e.g. ``voltmeter_x``), where it is
    connected (a serial URL, ``host:port/unit``) and, where there was one, the command that was sent.
    ``port`` and ``message`` may be catalogue texts (`drivers.texts.said`): the error is then said in
    either language (`said`), its message in English; a plain message is the driver's own words.
    """

    def __init__(self, instrument: str, port: str | Said, message: str | Said, *, sent: str | None = None) -> None:
        self.port_said = port if isinstance(port, dict) else verbatim(port)
        self.reason_said = message if isinstance(message, dict) else verbatim(message, "en")
        self.instrument, self.sent = instrument, sent
        self.port = port if isinstance(port, str) else render(port, "en")
        self.reason = message if isinstance(message, str) else render(message, "en")
        detail = f" after sending {sent!r}" if sent is not None else ""
        super().__init__(f"{self.instrument} on {self.port}: {self.reason}{detail}")

    @property
    def said(self) -> Said:
        """The error as the catalogue says it (`drivers.texts.render` gives `str` of it in English)."""
        sent = said("driver.sent", sent=repr(self.sent)) if self.sent is not None else ""
        return said("driver.error", instrument=self.instrument, port=self.port_said, reason=self.reason_said, sent=sent)


def said_of(error: BaseException) -> Said:
    """What ``error`` says: its catalogue form where it has one (a `DriverError`, an error with a ``said``),
    else its own words, in English (an unexpected exception's), marked where a text says it in Russian."""
    what = getattr(error, "said", None)
    return what if isinstance(what, dict) else verbatim(str(error), "en")
