"""The message an FMI call error reports: the one that fits the status returned."""

from __future__ import annotations

from cosim.master.fmu_messages import RecentMessages

OK, WARNING, DISCARD, ERROR, FATAL, PENDING = range(6)


def test_the_reason_is_the_latest_message_at_the_status_returned_or_worse():
    """Progress at info level before the failure and clean-up after it do not hide the
    reason; an error logged for a discarded step is the discard's reason."""
    log = RecentMessages()
    log.add(OK, "step 14 done, 3 Newton iterations")
    log.add(ERROR, "t = 0.07 s: Newton did not converge")
    log.add(OK, "freeing work arrays")
    assert log.reason(ERROR) == "t = 0.07 s: Newton did not converge"
    log.add(ERROR, "contact point off the deck")
    assert log.reason(DISCARD) == "contact point off the deck"
    log.add(FATAL, "out of memory")
    assert log.reason(PENDING) == "out of memory"  # Pending is matched like Fatal


def test_a_failure_reports_no_old_message_as_its_reason():
    """Once an error took its reason the log is empty; a later failure with only an info
    message says that it is the last one logged, and one with none says nothing."""
    log = RecentMessages()
    log.add(ERROR, "first failure")
    assert log.reason(ERROR) == "first failure"
    assert log.reason(ERROR) == ""
    log.add(OK, "step 15 done")
    assert log.reason(ERROR) == "the last message logged: step 15 done"
    log.add(WARNING, "step size reduced")
    log.add(OK, "step 16 done")
    assert log.reason(ERROR) == "step size reduced"  # no error: the latest warning or worse


def test_only_the_last_messages_are_kept():
    log = RecentMessages(keep=2)
    for n in range(5):
        log.add(ERROR, f"message {n}")
    assert log.last == "message 4"
    assert log.reason(ERROR) == "message 4"
    assert log.last == ""


def test_the_errors_of_initialisation_are_those_logged_since_the_log_was_cleared():
    """What ``FmuSubsystem.initialize`` reports for a pythonfmu slave that logs its failure
    and returns fmi2OK: the error-level messages since it cleared the log, in order."""
    log = RecentMessages()
    log.add(ERROR, "an error while instantiating, reported then")
    log.clear()
    log.add(OK, "reading the parameter file")
    log.add(ERROR, "no such parameter file")
    log.add(FATAL, "cannot go on")
    assert log.at_least(ERROR) == ["no such parameter file", "cannot go on"]
