"""tplfd.vision"""
