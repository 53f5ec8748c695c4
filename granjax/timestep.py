"""Time-step advisor: a contact must be resolved by at least z = t_c/dt = 50 steps (sec 5.2.2)."""

from granjax._validation import require_in_range

MIN_STEPS_PER_CONTACT = 50


def advise_time_step(contact_time, time_step=None, *, min_steps_per_contact=MIN_STEPS_PER_CONTACT):
    """Return a safe time step [s], or check a requested one and refuse it with the reason.

    Args:
      contact_time: contact duration t_c [s].
      time_step: requested dt [s]; ``None`` returns ``t_c / min_steps_per_contact``.
      min_steps_per_contact: the smallest z accepted (thesis: z = 50...100). At z = 50 the
        head-on restitution is within 0.2 % of the requested value (tests/test_contact.py).
    """
    require_in_range("contact_time", contact_time, 0.0, low_open=True)
    limit = contact_time / min_steps_per_contact
    if time_step is None:
        return limit
    require_in_range("time_step", time_step, 0.0, low_open=True)
    if time_step > limit * (1.0 + 1e-9):
        raise ValueError(
            f"time_step = {time_step:g} s is unsafe: a contact of t_c = {contact_time:g} s would be resolved by "
            f"only z = t_c/dt = {contact_time / time_step:.3g} steps (at least {min_steps_per_contact} needed, "
            f"thesis sec 5.2.2); allowed: time_step <= {limit:g} s"
        )
    return float(time_step)
