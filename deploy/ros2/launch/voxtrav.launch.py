"""ROS 2 launch file for the voxtrav daemon (docs/ros2.md).

Installed as <prefix>/share/voxtrav/launch/voxtrav.launch.py; run it by path:

  ros2 launch <prefix>/share/voxtrav/launch/voxtrav.launch.py config:=/path/to/voxtrav.yaml
      [model:=/path/to/model.vxw] [rviz:=true] [voxtrav:=/path/to/voxtrav]

Arguments:
  config   the daemon's YAML configuration (docs/daemon.md). Default: /etc/voxtrav/voxtrav.yaml
           when that file exists (the voxtrav Debian package's, whose model.path is the shipped
           model), else <prefix>/share/voxtrav/voxtrav.yaml (the defaults; model.path empty, so
           give model:=).
  model    a .vxw model file, passed as --model (overrides model.path); '' keeps model.path.
  voxtrav  the daemon executable. Default: <prefix>/bin/voxtrav when it exists, else 'voxtrav'
           looked up on PATH.
  rviz     'true' also starts rviz2 with <prefix>/share/voxtrav/rviz/voxtrav.rviz.

The daemon is not an rclcpp node: it is started as a plain process (launch.actions.ExecuteProcess)
and speaks DDS itself, under ROS 2's topic and type names. Its DDS domain is ROS_DOMAIN_ID from the
environment unless the configuration's dds.domain sets one. Ctrl-C sends it SIGINT, on which it
stops cleanly.
"""

import os

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, ExecuteProcess, OpaqueFunction
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration

# <prefix>/share/voxtrav/launch/voxtrav.launch.py -> <prefix>/share/voxtrav and <prefix>.
SHARE_DIR = os.path.dirname(os.path.dirname(os.path.realpath(__file__)))
PREFIX = os.path.dirname(os.path.dirname(SHARE_DIR))
PACKAGE_CONFIG = '/etc/voxtrav/voxtrav.yaml'


def default_config():
    if os.path.isfile(PACKAGE_CONFIG):
        return PACKAGE_CONFIG
    return os.path.join(SHARE_DIR, 'voxtrav.yaml')


def default_executable():
    installed = os.path.join(PREFIX, 'bin', 'voxtrav')
    return installed if os.access(installed, os.X_OK) else 'voxtrav'


def daemon_command(config, model, executable):
    """The daemon's command line for the resolved argument values."""
    cmd = [executable, '--config', config]
    if model:
        cmd += ['--model', model]
    return cmd


def _start_daemon(context):
    cmd = daemon_command(LaunchConfiguration('config').perform(context),
                         LaunchConfiguration('model').perform(context),
                         LaunchConfiguration('voxtrav').perform(context))
    return [ExecuteProcess(cmd=cmd, name='voxtrav', output='screen')]


def generate_launch_description():
    return LaunchDescription([
        DeclareLaunchArgument('config', default_value=default_config(),
                              description='voxtrav YAML configuration (docs/daemon.md)'),
        DeclareLaunchArgument('model', default_value='',
                              description='.vxw model file; overrides model.path when not empty'),
        DeclareLaunchArgument('voxtrav', default_value=default_executable(),
                              description='the voxtrav daemon executable'),
        DeclareLaunchArgument('rviz', default_value='false',
                              description='also start rviz2 with share/voxtrav/rviz/voxtrav.rviz'),
        OpaqueFunction(function=_start_daemon),
        ExecuteProcess(cmd=['rviz2', '-d', os.path.join(SHARE_DIR, 'rviz', 'voxtrav.rviz')],
                       name='rviz2', output='screen',
                       condition=IfCondition(LaunchConfiguration('rviz'))),
    ])
