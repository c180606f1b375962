"""imsc_opt: verify the analytic IMSC optimal controls of NASA CR-3760 (Meirovitch and
Shenhar, 1984) for large flexible spacecraft against direct transcription.

Data flows one way: structure -> modal model -> control setup -> closed-form laws ->
numerical counterparts -> checks and gaps -> reports.
"""

__version__ = "0.1.0"
