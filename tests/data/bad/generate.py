#!/usr/bin/env python3
"""Writes the malformed BVH files of this folder and `expected.tsv` (file, error kind, line).

Each file breaks the small valid file BASE in exactly one way. Run from anywhere:
    python3 tests/data/bad/generate.py
"""
import os

HERE = os.path.dirname(os.path.abspath(__file__))
BASE = """HIERARCHY
ROOT Hips
{
\tOFFSET 0 0 0
\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
\tJOINT Spine
\t{
\t\tOFFSET 0 10 0
\t\tCHANNELS 3 Zrotation Xrotation Yrotation
\t\tEnd Site
\t\t{
\t\t\tOFFSET 0 5 0
\t\t}
\t}
}
MOTION
Frames: 2
Frame Time: 0.0333333
0 90 0 0 0 0 0 0 0
1 90 0 0 0 0 10 0 0
"""
LINES = BASE.split("\n")  # LINES[i] is line i + 1


def replace(line_no, text):
    lines = list(LINES)
    lines[line_no - 1] = text
    return "\n".join(lines)


def cut_after(line_no, keep_newline=True):
    return "\n".join(LINES[:line_no]) + ("\n" if keep_newline else "")


def insert_before(line_no, text):
    lines = list(LINES)
    lines.insert(line_no - 1, text)
    return "\n".join(lines)


def delete(line_no):
    lines = list(LINES)
    del lines[line_no - 1]
    return "\n".join(lines)


deep = "HIERARCHY\nROOT r\n{\n" + "".join(f"JOINT j{i}\n{{\n" for i in range(600)) + "}\n" * 601 + "MOTION\nFrames: 0\nFrame Time: 0.1\n"

CASES = [
    # (file, content, kind, line)
    ("empty.bvh", "", "Empty", 1),
    ("whitespace_only.bvh", " \n\t\r\n  ", "Empty", 1),
    ("no_hierarchy_keyword.bvh", "\n".join(LINES[1:]), "UnexpectedToken", 1),
    ("binary_garbage.bvh", "\x00\x01\x02\xff\xfe garbage", "UnexpectedToken", 1),
    ("truncated_in_hierarchy.bvh", cut_after(8), "UnclosedBrace", 7),
    ("truncated_before_frames.bvh", cut_after(16), "UnexpectedEof", 17),
    ("truncated_frames_missing.bvh", cut_after(19), "TooFewFrames", 20),
    ("truncated_mid_line.bvh", cut_after(19) + "1 90 0 0", "WrongValueCount", 20),
    ("too_many_values.bvh", replace(19, "0 90 0 0 0 0 0 0 0 7"), "WrongValueCount", 19),
    ("too_few_values.bvh", replace(20, "1 90 0 0 0 0 10 0"), "WrongValueCount", 20),
    ("non_numeric_value.bvh", replace(19, "0 90 abc 0 0 0 0 0 0"), "InvalidNumber", 19),
    ("comma_decimal_value.bvh", replace(20, "1 90 0 0 0 0 10,5 0 0"), "InvalidNumber", 20),
    ("exponent_without_digits.bvh", replace(19, "0 90 1e 0 0 0 0 0 0"), "InvalidNumber", 19),
    ("nan_value.bvh", replace(19, "0 90 NaN 0 0 0 0 0 0"), "NonFinite", 19),
    ("inf_value.bvh", replace(20, "1 90 0 0 0 0 inf 0 0"), "NonFinite", 20),
    ("extra_close_brace.bvh", insert_before(16, "}"), "UnmatchedCloseBrace", 16),
    ("missing_close_brace.bvh", delete(14), "UnclosedBrace", 3),
    ("missing_motion.bvh", cut_after(15), "MissingMotion", 16),
    ("too_many_frame_lines.bvh", BASE + "2 90 0 0 0 0 10 0 0\n", "TooManyFrames", 21),
    ("frames_not_a_number.bvh", replace(17, "Frames: two"), "InvalidNumber", 17),
    ("frames_negative.bvh", replace(17, "Frames: -2"), "InvalidNumber", 17),
    ("frames_keyword_missing.bvh", delete(17), "UnexpectedToken", 17),
    ("frame_time_missing.bvh", delete(18), "UnexpectedToken", 18),
    ("frame_time_negative.bvh", replace(18, "Frame Time: -0.03"), "InvalidNumber", 18),
    ("frame_time_nan.bvh", replace(18, "Frame Time: nan"), "NonFinite", 18),
    ("frame_time_trailing_text.bvh", replace(18, "Frame Time: 0.03 fps"), "UnexpectedToken", 18),
    ("unknown_channel.bvh", replace(9, "\t\tCHANNELS 3 Zrotation Wrotation Yrotation"), "UnknownChannel", 9),
    ("channel_count_too_high.bvh", replace(9, "\t\tCHANNELS 4 Zrotation Xrotation Yrotation"), "ChannelCountMismatch", 10),
    ("channel_count_not_a_number.bvh", replace(9, "\t\tCHANNELS three Zrotation Xrotation Yrotation"), "InvalidNumber", 9),
    ("two_channels_lines.bvh", insert_before(10, "\t\tCHANNELS 1 Xrotation"), "UnexpectedToken", 10),
    ("offset_missing_value.bvh", replace(8, "\t\tOFFSET 0 10"), "InvalidNumber", 9),
    ("offset_non_numeric.bvh", replace(4, "\tOFFSET 0 zero 0"), "InvalidNumber", 4),
    ("offset_infinite.bvh", replace(12, "\t\t\tOFFSET 0 inf 0"), "NonFinite", 12),
    ("joint_without_name.bvh", replace(6, "\tJOINT"), "MissingName", 6),
    ("brace_in_name.bvh", replace(6, "\tJOINT Spine{ {"), "BraceInName", 6),
    ("joint_without_brace.bvh", delete(7), "UnexpectedToken", 7),
    ("end_without_site.bvh", replace(10, "\t\tEnd"), "UnexpectedToken", 11),
    ("channels_in_end_site.bvh", insert_before(13, "\t\t\tCHANNELS 1 Xrotation"), "UnexpectedToken", 13),
    ("joint_in_end_site.bvh", insert_before(13, "\t\t\tJOINT Nope"), "UnexpectedToken", 13),
    ("root_inside_joint.bvh", replace(6, "\tROOT Spine"), "UnexpectedToken", 6),
    ("joint_at_top_level.bvh", replace(2, "JOINT Hips"), "UnexpectedToken", 2),
    ("no_root.bvh", "HIERARCHY\nMOTION\nFrames: 0\nFrame Time: 0.1\n", "NoRoot", 2),
    ("stray_token_in_joint.bvh", insert_before(9, "\t\tSCALE 1 1 1"), "UnexpectedToken", 9),
    ("nesting_too_deep.bvh", deep, "TooDeep", 5 + 2 * 511),
]


def main():
    for name in os.listdir(HERE):
        if name.endswith(".bvh"):
            os.remove(os.path.join(HERE, name))
    with open(os.path.join(HERE, "expected.tsv"), "w", newline="\n") as tsv:
        tsv.write("file\tkind\tline\n")
        for name, content, kind, line in CASES:
            with open(os.path.join(HERE, name), "wb") as f:
                f.write(content.encode("latin-1"))
            tsv.write(f"{name}\t{kind}\t{line}\n")
    print(f"wrote {len(CASES)} malformed files")


if __name__ == "__main__":
    main()
