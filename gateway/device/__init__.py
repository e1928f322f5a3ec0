"""The board itself: the settings a gateway may ask for, the command link, the device control and summary, flashing."""
