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

    def __init__(
        self, instrument: str, port: str | Said, message: str | Said, *, sent: str | Said | None = None
    ) -> None:
        self.instrument = instrument
        self.port_said = port if isinstance(port, dict) else verbatim(port)
        self.reason_said = message if isinstance(message, dict) else verbatim(message, "en")
        self.sent_said = sent if isinstance(sent, dict) or sent is None else verbatim(sent)
        self.port, self.reason = render(self.port_said, "en"), render(self.reason_said, "en")
        self.sent = None if self.sent_said is None else render(self.sent_said, "en")
        super().__init__(render(self.said, "en"))

    @property
    def said(self) -> Said:
        """The error as the catalogue says it (its message is this in English)."""
        sent = said("driver.sent", sent=self.sent_said) if self.sent_said is not None else ""
        return said("driver.error", instrument=self.instrument, port=self.port_said, reason=self.reason_said, sent=sent)


def said_of(error: BaseException) -> Said:
    """What ``error`` says: its catalogue form where it has one (a `DriverError`, an error with a ``said``),
    else its own words, in English (an unexpected exception's), marked where a text says it in Russian."""
    what = getattr(error, "said", None)
    return what if isinstance(what, dict) else verbatim(str(error), "en")
