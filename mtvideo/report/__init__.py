"""The self-contained HTML reports: ``<stem>.report.html`` for a video and ``report.html`` for a
folder. Everything is inline (SVG figures, the frame as a PNG data URI, a few lines of script to
sort the table), so a report opens offline in any browser, from a USB stick (docs/report.md).
"""
