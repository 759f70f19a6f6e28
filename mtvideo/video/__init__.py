"""Video input and output.

Decoding goes through PyAV (FFmpeg), so any container and codec FFmpeg reads works; frames come
out as RGB arrays with their decode index and presentation time, rotated upright when the file
carries rotation metadata. Writing produces H.264 MP4 (yuv420p, faststart) that ordinary players
and browsers play.
"""

from mtvideo.video.frame import Frame
from mtvideo.video.probe import VideoInfo, probe_video
from mtvideo.video.reader import VideoReader, open_video
from mtvideo.video.writer import VideoWriter

__all__ = ["Frame", "VideoInfo", "VideoReader", "VideoWriter", "open_video", "probe_video"]
