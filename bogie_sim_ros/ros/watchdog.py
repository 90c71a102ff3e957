"""Command watchdog: what the simulator does when the controller falls silent.

With ``command_timeout`` > 0, once a valid command has been received, simulated time running
more than ``command_timeout`` past the newest one times the watchdog out: the brake is released
(``command_timeout_action: release``: brake torque and shoe force to zero) or held (``hold``).
The next valid command clears the time-out.
"""
from dataclasses import dataclass

__all__ = ['Watchdog']


@dataclass
class Watchdog:
    """State of the command watchdog (physics thread only).

    Parameters
    ----------
    timeout : float
        ``command_timeout``, s of simulated time (0 = no watchdog).
    action : str
        ``command_timeout_action``: 'release' or 'hold'.
    """

    timeout: float
    action: str
    timed_out: bool = False

    def update(self, sim, logger, got_commands: bool, last_command_time: float | None) -> bool:
        """Run once before every step; return True when its state changed (diagnostics).

        Parameters
        ----------
        sim : Simulation
            Its brake is released on a time-out with action 'release'.
        logger : rclpy logger
            One line when timing out and when commands resume.
        got_commands : bool
            New valid commands arrived since the last call.
        last_command_time : float or None
            Simulation time of the newest valid command, s (None: none since start or reset).
        """
        if got_commands and self.timed_out:
            self.timed_out = False
            logger.info(f'commands resumed at t = {sim.time:.3f} s')
            return True
        if (self.timeout > 0.0 and last_command_time is not None and not self.timed_out
                and sim.time - last_command_time > self.timeout):
            self.timed_out = True
            if self.action == 'release':
                sim.release_brakes()    # torques and shoe forces, or pressure demands
                what = 'brake released'
            else:
                what = 'brake held'
            logger.warning(
                f'no command for {sim.time - last_command_time:.3f} s (command_timeout '
                f'{self.timeout:g} s): {what}')
            return True
        return False

    def status_message(self) -> str:
        """Return the simulator diagnostic's message while timed out."""
        return (f'controller silent for > {self.timeout:g} s: brake '
                f'{"released" if self.action == "release" else "held"}')
