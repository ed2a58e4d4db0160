"""dynmodel.align"""
