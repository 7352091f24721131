"""A gamepad injected into a Meshcat page: the browser's
``navigator.getGamepads`` replaced, before the page's scripts run, by one
that reports ``window.pad`` (a standard-mapping pad), so a test sets the
sticks and buttons the page then sends to the server."""

INIT_SCRIPT = """
window.pad = null;
window.padEvents = [];
const realGetGamepads = navigator.getGamepads;
navigator.getGamepads = () => window.pad === null ? [] : [{
  index: 0, connected: true, id: 'injected standard pad',
  mapping: 'standard', timestamp: performance.now(),
  axes: window.pad.axes.slice(),
  buttons: window.pad.buttons.map(v => ({value: v, pressed: v > 0.5})),
}];
"""


def connect_pad(page):
    """Plugs the injected pad in: centred sticks, nothing pressed."""
    page.evaluate("window.pad = {axes: [0, 0, 0, 0], buttons: "
                  "new Array(17).fill(0)}")


def set_pad(page, *, axes=None, buttons=None) -> float:
    """Sets the pad's axes ({index: value}) and buttons ({index: value});
    returns the page's clock (s since the epoch) at the change."""
    return page.evaluate(
        """([axes, buttons]) => {
             for (const [k, v] of Object.entries(axes)) window.pad.axes[k] = v;
             for (const [k, v] of Object.entries(buttons))
               window.pad.buttons[k] = v;
             return Date.now() / 1000; }""",
        [{str(k): v for k, v in (axes or {}).items()},
         {str(k): v for k, v in (buttons or {}).items()}])




def schedule_pad(page, delay_s, *, axes=None, buttons=None):
    """Sets the pad's axes and buttons ``delay_s`` from now, by the page's
    own timer, so the simulation runs on meanwhile; the page's clock at the
    change is appended to ``window.padEvents`` (pad_event_times)."""
    page.evaluate(
        """([delay, axes, buttons]) => setTimeout(() => {
             for (const [k, v] of Object.entries(axes)) window.pad.axes[k] = v;
             for (const [k, v] of Object.entries(buttons))
               window.pad.buttons[k] = v;
             window.padEvents.push(Date.now() / 1000); }, delay * 1000)""",
        [delay_s, {str(k): v for k, v in (axes or {}).items()},
         {str(k): v for k, v in (buttons or {}).items()}])


def pad_event_times(page):
    """The page's clock (s since the epoch) at each scheduled change."""
    return page.evaluate("window.padEvents")


def unplug_pad_later(page, delay_s):
    """Unplugs the pad ``delay_s`` from now (the page then reports none),
    its clock at the change appended to ``window.padEvents``."""
    page.evaluate(
        """delay => setTimeout(() => { window.pad = null;
             window.padEvents.push(Date.now() / 1000); }, delay * 1000)""",
        delay_s)
