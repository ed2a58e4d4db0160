"""dynmodel.face"""
